"""dynamics_node: joint setpoints in, torque feedforward and its ACC/CENT/COR/GRV parts out."""

import functools
import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..interface import PART_TOPICS, SETPOINT_TOPIC, SETPOINT_TRAJECTORY_TOPIC, stamp_to_ns
from ..model.input_integrity import InputIntegrity
from ..model.setpoint_stream import check_limits, REJECT_REASONS, Rejected, SetpointStream
from ..model.torque_split import PARTS
from ..ros.node_main import run_node
from ..ros.params import declare_parameters, joint_limits
from ..ros.qos import DIAGNOSTICS_QOS, STREAM_QOS
from ..ros.queued import handle_queued
from ..ros.robot_model import other_publishers, RobotModelSource
from ..ros.single_publisher import SinglePublisherGuard
from ..ros.throttled_log import ThrottledLog

INF = float('inf')


#: At most this many queued setpoints are taken in one callback (see on_input).
DRAIN_LIMIT = 100
#: The part topics' reader counts are read from the middleware every this many samples.
PART_READER_REFRESH = 50
#: The parts published after TOTAL, for diagnosis.
DIAGNOSTIC_PARTS = tuple(p for p in PARTS if p != 'total')
PART_INDEX = {part: i for i, part in enumerate(PARTS)}


class DynamicsNode(Node):
    """Splits the torque of every setpoint by effect (the robot model) and publishes it."""

    NODE_NAME = 'dynamics_node'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        parameters = declare_parameters(self)
        self.robot = RobotModelSource(self)
        self.input = parameters['input']
        self.max_gap = parameters['max_gap']
        self.command_topic = parameters['effort_command_topic']
        self.trajectory_topic = parameters['trajectory_output_topic']
        period = parameters['diagnostics_period']
        log_period = parameters['error_log_period']
        self.executor_kind = parameters['executor']
        self.wait_for_subscribers = parameters['wait_for_subscribers']
        self.wait_for_part_subscribers = parameters['wait_for_part_subscribers']
        self._max_acceleration = parameters['max_acceleration']
        self._effort_limits = parameters['effort_limits']

        self.model = None
        self.integrity = InputIntegrity()
        self.middleware_lost = 0
        self.input_guard = None     # SinglePublisherGuard of the input, once subscribed
        self._rivals_reported = False
        self._last_sequence = None
        self.errors = ThrottledLog(self.get_logger(), log_period)
        self.accepted = 0
        self.rejected = dict.fromkeys(REJECT_REASONS, 0)
        self.streams_started = 0
        self._received_in_period = 0
        self._period_start = time.monotonic()

        # A part nobody reads is not published (serializing it costs as much as the model).
        # The reader counts are read from the middleware when the input opens, every
        # PART_READER_REFRESH samples and every diagnostics period (matched-event handlers
        # would make every executor wait slower); TOTAL is always published.
        self._part_readers = dict.fromkeys(PART_TOPICS, 1)
        self._samples_to_refresh = PART_READER_REFRESH
        self.publishers_by_part = {part: self.create_publisher(JointState, topic, STREAM_QOS)
                                   for part, topic in PART_TOPICS.items()}
        self.command_publisher = (
            self.create_publisher(Float64MultiArray, self.command_topic, STREAM_QOS)
            if self.command_topic else None)
        self.trajectory_publisher = (
            self.create_publisher(JointTrajectory, self.trajectory_topic, STREAM_QOS)
            if self.trajectory_topic else None)
        self.diagnostics_publisher = self.create_publisher(
            DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        self.input_topic = (SETPOINT_TOPIC if self.input == 'joint_states'
                            else SETPOINT_TRAJECTORY_TOPIC)
        self.subscription = None
        self.diagnostics_timer = self.create_timer(period, self.publish_diagnostics)
        self.robot.start(self.use_model)

    def refresh_part_readers(self):
        """Read every part topic's matched subscription count from the middleware."""
        for part, publisher in self.publishers_by_part.items():
            self._part_readers[part] = publisher.get_subscription_count()
        self._samples_to_refresh = PART_READER_REFRESH

    def use_model(self, model):
        """Compute with ``model`` from now on (its joints name every output)."""
        self.joint_names = list(model.joint_names)
        self.max_acceleration = joint_limits('max_acceleration', self._max_acceleration,
                                             self.joint_names)
        self.effort_limits = joint_limits('effort_limits', self._effort_limits,
                                          self.joint_names)
        self._check_acceleration = any(v < INF for v in self.max_acceleration)
        self._check_effort = any(v < INF for v in self.effort_limits)
        self.model = model
        self.stream = SetpointStream(self.joint_names, self.max_gap)
        self._outputs = {part: JointState(name=self.joint_names) for part in PARTS}
        self.start_input()

    def start_input(self):
        """Subscribe to the input now, or once the outputs have their subscribers."""
        if self.wait_for_subscribers or self.wait_for_part_subscribers:
            # A steady clock, so the gate also opens before /clock runs under use_sim_time.
            self._gate_timer = self.create_timer(
                0.02, self.subscribe_when_outputs_matched,
                clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info(
                f'waiting for {self.wait_for_subscribers} subscriber(s) of the feedforward '
                f'and {self.wait_for_part_subscribers} of each part before subscribing to '
                f'{self.input_topic}')
        else:
            self.subscribe_input()

    def outputs_matched(self) -> bool:
        """Tell whether every output has the subscriptions the wait parameters ask for."""
        feedforward = [p for p in (self.publishers_by_part['total'], self.command_publisher,
                                   self.trajectory_publisher) if p is not None]
        parts = [p for part, p in self.publishers_by_part.items() if part != 'total']
        return (all(p.get_subscription_count() >= self.wait_for_subscribers
                    for p in feedforward)
                and all(p.get_subscription_count() >= self.wait_for_part_subscribers
                        for p in parts))

    def subscribe_when_outputs_matched(self):
        """Open the input once nothing computed can be lost to a not-yet-matched reader."""
        if self.outputs_matched():
            self._gate_timer.cancel()
            self.destroy_timer(self._gate_timer)
            self.subscribe_input()

    def subscribe_input(self):
        self.refresh_part_readers()
        msg_type, handler = ((JointState, self.on_joint_state) if self.input == 'joint_states'
                             else (JointTrajectory, self.on_trajectory))
        callback = functools.partial(self.on_input, handler)
        if self.executor_kind == 'events':
            # rclpy 7.1.6's EventsExecutor raises SystemError on callbacks that take the
            # message info: without sequence numbers, only stamp gaps count missed samples.
            callback = functools.partial(handler, info=None)
            self.get_logger().warning(
                'executor events: no message info (rclpy 7.1.6), so missed input is counted '
                'from stamp gaps only and late joins are not detected')
        self.subscription = self.create_subscription(
            msg_type, self.input_topic, callback, STREAM_QOS,
            event_callbacks=SubscriptionEventCallbacks(message_lost=self.on_message_lost))
        self.input_guard = SinglePublisherGuard(
            self, self.subscription, 'no feedforward is published until one is left',
            ': a new stream starts (its first sample has acceleration 0)',
            on_resolved=self.restart_stream)
        self.get_logger().info(
            f'computing feedforward for joints {self.joint_names} from '
            f'{self.subscription.topic_name} with {self.model.describe()}')

    # Input -----------------------------------------------------------------------------------
    def restart_stream(self):
        """
        Start a new stream once the input has one publisher again.

        While it has two or more, no sample is used: a backward difference across two
        publishers' streams is a wrong acceleration, and nothing tells their samples apart.
        """
        self.stream.reset()
        self.integrity.forget_publisher()
        self._last_sequence = None

    def admit(self, info, stamp_ns) -> bool:
        """Account for a received sample's sequence number; False if it must not be used."""
        if self.input_guard is not None and not self.input_guard.check():
            self.reject(Rejected('multiple_publishers',
                                 f'{self.subscription.topic_name} has more than one '
                                 'publisher'), stamp_ns)
            return False
        if info is None:
            return True
        sequence = info['publication_sequence_number']
        event = self.integrity.on_sequence(sequence)
        if event.new_publisher:
            self.stream.reset()
            self._last_sequence = None
        if event.joined_late:
            self.get_logger().warning(
                f'[joined_late] the stream on {self.subscription.topic_name} began before '
                f'this node received it: its first {event.missed} sample(s) were missed '
                f'(first sequence number {sequence}; the node joined late, or they were '
                'dropped from the head of its queue)')
        elif event.missed:
            self.errors.error('missed', f'{event.missed} setpoint(s) before the one stamped '
                              f'{stamp_ns} ns never arrived (sequence {sequence})')
        return True

    def rival_publishers(self, topic):
        """Return the other nodes that publish ``topic`` (our output); log when that starts."""
        rivals = other_publishers(self, topic)
        if rivals and not self._rivals_reported:
            self.get_logger().error(
                f'[feedforward_publishers] {", ".join(rivals)} also publish {topic}: a '
                'controller listening there gets the samples of every one of them')
        self._rivals_reported = bool(rivals)
        return rivals

    def on_message_lost(self, info):
        self.middleware_lost += info.total_count_change

    def on_input(self, handler, msg, info):
        """
        Handle a setpoint, then the ones already queued behind it (at most DRAIN_LIMIT).

        The SingleThreadedExecutor rebuilds its wait set and wraps a task around every
        callback, which at 1 kHz costs more than the model; taking the queued messages here
        keeps up with the input and changes nothing else: the same messages, in order, with
        their message info.
        """
        handler(msg, info)
        handle_queued(self.subscription, handler, DRAIN_LIMIT)

    def on_joint_state(self, msg: JointState, info):
        self._received_in_period += 1
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if not self.admit(info, stamp_ns):
            return
        try:
            sample = self.stream.from_joint_state(stamp_ns, msg.name, msg.position,
                                                  msg.velocity)
        except Rejected as exc:
            self.reject(exc, stamp_ns)
            return
        self.compute_and_publish(sample, msg.header, info)

    def on_trajectory(self, msg: JointTrajectory, info):
        self._received_in_period += 1
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if not self.admit(info, stamp_ns):
            return
        if len(msg.points) != 1:
            self.reject(Rejected('bad_point_count',
                                 f'expected exactly one point, got {len(msg.points)}'), stamp_ns)
            return
        point = msg.points[0]
        stamp_ns += stamp_to_ns(point.time_from_start)
        try:
            sample = self.stream.from_trajectory_point(
                stamp_ns, msg.joint_names, point.positions, point.velocities,
                point.accelerations)
        except Rejected as exc:
            self.reject(exc, stamp_ns)
            return
        self.compute_and_publish(sample, msg.header, info)

    def reject(self, exc: Rejected, stamp_ns: int):
        self.rejected[exc.reason] += 1
        self.errors.error(exc.reason, f'rejected setpoint stamped {stamp_ns} ns: {exc}')

    # Output ----------------------------------------------------------------------------------
    def compute_and_publish(self, sample, header, info):
        try:
            if self._check_acceleration:
                check_limits(sample.qdd, self.max_acceleration, self.joint_names,
                             'acceleration_limit', 'acceleration', 'rad/s^2')
            parts = self.model.split_one(sample.q, sample.qd, sample.qdd)
            total = parts[-1]
            if not all(map(math.isfinite, total)):
                raise Rejected('non_finite_result', f'torque is not finite for q={sample.q} '
                               f'qd={sample.qd} qdd={sample.qdd}')
            if self._check_effort:
                check_limits(total, self.effort_limits, self.joint_names, 'effort_limit',
                             'feedforward TOTAL', 'N m')
        except Rejected as exc:
            self.reject(exc, sample.stamp_ns)
            return
        # TOTAL first (what a controller waits for), then the bookkeeping and the diagnostic
        # parts; the messages are built once and refilled, as publish() serializes at once.
        msg = self._outputs['total']
        msg.header = header
        msg.effort = total
        self.publishers_by_part['total'].publish(msg)
        if self.command_publisher is not None:
            self.command_publisher.publish(Float64MultiArray(data=list(total)))
        if self.trajectory_publisher is not None:
            point = JointTrajectoryPoint(
                positions=list(sample.q), velocities=list(sample.qd),
                accelerations=list(sample.qdd), effort=list(total))
            self.trajectory_publisher.publish(JointTrajectory(
                header=header, joint_names=self.joint_names, points=[point]))
        if sample.new_stream:
            self.streams_started += 1
            self.integrity.new_stream()
        else:
            consecutive = info is None or (
                info['publication_sequence_number'] == (self._last_sequence or -1) + 1)
            missed = self.integrity.on_interval(
                sample.stamp_ns - self.stream.last_stamp_ns, consecutive)
            if missed:
                self.errors.error('missed', f'stamp gap before {sample.stamp_ns} ns: about '
                                  f'{missed} sample period(s) without a setpoint')
        self.stream.accept(sample)
        self._last_sequence = None if info is None else info['publication_sequence_number']
        self.accepted += 1
        self._samples_to_refresh -= 1
        if not self._samples_to_refresh:
            self.refresh_part_readers()
        for part in DIAGNOSTIC_PARTS:
            if self._part_readers[part]:
                msg = self._outputs[part]
                msg.header = header
                msg.effort = parts[PART_INDEX[part]]
                self.publishers_by_part[part].publish(msg)

    def publish_diagnostics(self):
        now = time.monotonic()
        elapsed = max(now - self._period_start, 1e-9)
        rate = self._received_in_period / elapsed
        self._received_in_period = 0
        self._period_start = now
        rejected = sum(self.rejected.values())
        missed = self.integrity.missed
        self.refresh_part_readers()
        feedforward = self.publishers_by_part['total'].topic_name
        rivals = self.rival_publishers(feedforward)
        publishers = 0
        if self.subscription is not None:
            self.input_guard.check()
            publishers = self.subscription.get_publisher_count()
        status = DiagnosticStatus()
        status.name = f'{self.get_name()}: setpoint input'
        status.hardware_id = self.get_fully_qualified_name()
        text = (f'{self.accepted} accepted, {rejected} rejected, {missed} missed, '
                f'{rate:.1f} msg/s on {self.input_topic}')
        if self.model is None:
            status.level = DiagnosticStatus.ERROR if self.robot.error else DiagnosticStatus.OK
            text = self.robot.waiting_text()
        elif self.subscription is None:
            status.level = DiagnosticStatus.OK
            text += ' (waiting for subscribers)'
        elif self.input_guard.conflict:
            status.level = DiagnosticStatus.ERROR
            text = (f'{publishers} publishers on {self.subscription.topic_name} '
                    f'({", ".join(self.input_guard.publisher_names())}): no feedforward '
                    'published; '
                    + text)
        elif rivals:
            status.level = DiagnosticStatus.ERROR
            text = (f'{len(rivals) + 1} publishers on {feedforward} ({", ".join(rivals)} and '
                    'this node): its listeners receive the samples of all of them; ' + text)
        else:
            status.level = (DiagnosticStatus.WARN if rejected or missed or self.middleware_lost
                            else DiagnosticStatus.OK)
        if self.integrity.late_joins:
            text += f'; joined {self.integrity.late_joins} stream(s) late'
        status.message = text
        values = {'accepted': self.accepted, 'rejected': rejected,
                  'streams_started': self.streams_started, 'input_rate_hz': f'{rate:.3f}',
                  'publishers': publishers, 'missed': missed,
                  'missed.before_join': self.integrity.missed_before_join,
                  'missed.sequence_gaps': self.integrity.missed_in_sequence,
                  'missed.stamp_gaps': self.integrity.missed_in_stamps,
                  'missed.middleware_reported': self.middleware_lost,
                  'late_joins': self.integrity.late_joins,
                  'feedforward_publishers': len(rivals) + 1}
        values.update({f'rejected.{reason}': n for reason, n in self.rejected.items()})
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        array.status = [status]
        self.diagnostics_publisher.publish(array)


def main(args=None):
    return run_node(DynamicsNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
