"""
trajectory_node: publishes the paper's bang-bang motion (or an excitation) as joint setpoints.

By default it plays one motion and exits (``hold_goal`` keeps it publishing the goal). With
``motion_service:=true`` it stays up and plays a motion each time its ``~/start_motion``
service (std_srvs/srv/Trigger) is called; the motion parameters (``case``,
``start_positions``, ``goal_positions``, ``duration``, ``average_speed``, ``peak_speed``) can
then be changed between motions through the standard parameter services, are validated
together when they are set, and are refused while a motion plays (docs/main_job.md).
``excitation_file`` plays the Fourier excitation excitation_trajectory writes instead, for
``excitation_periods`` periods, then (``hold_goal``) holds its end at rest.

Every motion starts only once the feedforward chain listens (``wait_for_feedforward``: a
node that subscribes to the setpoints and publishes ``feedforward_topic``), whoever else
listens already; :mod:`..ros.start_gate` has the rule.
"""

from fractions import Fraction
import time

from builtin_interfaces.msg import Duration
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration as RclDuration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..model.bang_bang_profile import sample_count
from ..model.fourier_trajectory import load_fourier_trajectory, PlayedExcitation
from ..model.motion import MotionError, resolve_motion
from ..parameter_schema import node_schema
from ..ros.node_main import run_node
from ..ros.params import declare_parameters, declare_spec, ParameterError
from ..ros.qos import STREAM_QOS
from ..ros.stamps import ns_to_time
from ..ros.start_gate import read_graph_view, StartGate

#: While a motion waits for its listeners, the graph is read at most this often [s].
GRAPH_CHECK_PERIOD = 0.01
#: The parameters that describe a motion; with motion_service they can change between motions.
MOTION_PARAMETERS = ('excitation_file', 'excitation_periods', 'case', 'start_positions',
                     'goal_positions', 'duration', 'average_speed', 'peak_speed')


class TrajectoryNode(Node):
    """Publishes samples t_k = k / rate, k = 0..N, of eqs. (3.5)-(3.9), stamped start + t_k."""

    NODE_NAME = 'trajectory_node'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.motion_service = declare_spec(self, node_schema(self.NODE_NAME)['motion_service'])
        parameters = declare_parameters(
            self, writable=MOTION_PARAMETERS if self.motion_service else ())
        self.joint_names = list(parameters['joint_names'])
        self.rate = parameters['rate']
        self.start_gate = StartGate(parameters['wait_for_feedforward'], {
            'states': parameters['wait_for_subscribers'],
            'trajectory': parameters['wait_for_trajectory_subscribers']})
        try:
            self.feedforward_topic = self.resolve_topic_name(parameters['feedforward_topic'])
        except _rclpy.RCLError as exc:
            raise ParameterError(f"parameter 'feedforward_topic' is not a topic name: "
                                 f"{parameters['feedforward_topic']!r} "
                                 f"({str(exc).split(', at ')[0]})") from None
        self.subscriber_timeout = parameters['subscriber_timeout']
        self.hold_goal = parameters['hold_goal']
        self.motion_gap = parameters['motion_gap']
        self.executor_kind = parameters['executor']
        self.whole_trajectory_topic = parameters['whole_trajectory_topic']
        if self.motion_service and self.hold_goal:
            raise ParameterError("parameters 'motion_service' and 'hold_goal' exclude each "
                                 'other: a held goal never ends, so no next motion could start')
        self._motion_values = {name: parameters[name] for name in MOTION_PARAMETERS}
        self._rate_fraction = Fraction(self.rate).limit_denominator(1_000_000)
        try:
            self.use_motion(self.resolve(self._motion_values))
        except MotionError as exc:
            raise ParameterError(str(exc)) from None

        self.state_publisher = self.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
        self.trajectory_publisher = self.create_publisher(
            JointTrajectory, 'joint_setpoint_trajectory', STREAM_QOS)
        self.whole_trajectory_publisher = (
            self.create_publisher(JointTrajectory, self.whole_trajectory_topic, STREAM_QOS)
            if self.whole_trajectory_topic else None)
        self.done = None if self.motion_service else Future()
        self.exit_code = 0
        self.next_index = 0
        self.start_ns = None
        #: Stamp [ns] of the last sample of the motion before (motion_service), or None.
        self.previous_last_ns = None
        self.playing = False
        self.timer = None
        self.get_logger().info(self.motion_text())
        if self.motion_service:
            self.add_on_set_parameters_callback(self.on_set_parameters)
            self.start_service = self.create_service(
                Trigger, '~/start_motion', self.on_start_motion)
            self.get_logger().info(
                f'motion service: call {self.start_service.srv_name} (std_srvs/srv/Trigger) '
                'to play the motion; set the motion parameters between motions')
        else:
            self.begin_motion()

    def resolve(self, values):
        """Resolve a motion from motion parameter values (an empty array: not given)."""
        def given(name):
            value = values[name]
            return None if value is None or len(value) == 0 else list(value)
        case = values['case']
        if values['excitation_file']:
            return self.resolve_excitation(values, given)
        if case and len(self.joint_names) != 2:
            raise MotionError(f"parameter 'case' is a motion of the paper's two joints, "
                              f'but joint_names has {len(self.joint_names)}')
        return resolve_motion(case, given('start_positions'), given('goal_positions'),
                              values['duration'], values['average_speed'],
                              values['peak_speed'], len(self.joint_names))

    def resolve_excitation(self, values, given):
        """Load the excitation file of ``values``; MotionError if it or the rest is wrong."""
        path = values['excitation_file']
        mixed = ['case'] if values['case'] else []
        mixed += [name for name in ('start_positions', 'goal_positions') if given(name)]
        mixed += [name for name in ('duration', 'average_speed', 'peak_speed') if values[name]]
        if mixed:
            raise MotionError(f"parameter 'excitation_file' is set: the motion is the "
                              f'excitation, so {", ".join(map(repr, mixed))} must not be')
        try:
            trajectory = load_fourier_trajectory(path)
        except ValueError as exc:
            raise MotionError(str(exc)) from None
        if list(trajectory.joint_names) != self.joint_names:
            raise MotionError(f'the excitation file {path!r} moves the joints '
                              f'{list(trajectory.joint_names)}, joint_names is '
                              f'{self.joint_names}: set joint_names to its joints')
        return PlayedExcitation(trajectory, values['excitation_periods'])

    def use_motion(self, motion):
        """Make ``motion`` (a bang-bang Motion or a PlayedExcitation) the next one."""
        self.case = self._motion_values['case']
        self.motion = motion
        self.start, self.goal, self.duration = motion.start, motion.goal, motion.duration
        self.last_index = sample_count(self.duration, self.rate)

    def profile(self, offsets):
        """Return q, qd, qdd (N, n) at the offsets [ns] from the start of the motion."""
        return self.motion.evaluate([o * 1e-9 for o in offsets])

    def motion_text(self):
        """Describe the motion in one line for the log and the service's answer."""
        samples = f'{self.last_index + 1} samples at {self.rate} Hz'
        if isinstance(self.motion, PlayedExcitation):
            return (f'excitation {self._motion_values["excitation_file"]}: '
                    f'{self.motion.periods} x {self.motion.trajectory.period} s from '
                    f'{[round(v, 6) for v in self.start]} rad, {samples}')
        return (f'{self.case or "motion"}: {self.start} -> {self.goal} rad in '
                f'{self.duration} s, {samples}')

    def busy_text(self):
        """Say what the node is doing while a motion is on (for a refusal)."""
        if self.start_ns is None:
            return f'{self.case or "a motion"} is waiting for its subscribers'
        return (f'{self.case or "a motion"} is playing ({self.next_index} of '
                f'{self.last_index + 1} samples published)')

    def on_set_parameters(self, parameters):
        """Validate new motion parameters together; refuse them while a motion is on."""
        changed = {p.name: p.value for p in parameters if p.name in MOTION_PARAMETERS}
        if not changed:
            return SetParametersResult(successful=True)
        if self.playing:
            return SetParametersResult(
                successful=False, reason=f'{self.busy_text()}: set the motion parameters '
                'once it has ended')
        values = {**self._motion_values, **changed}
        try:
            motion = self.resolve(values)
        except MotionError as exc:
            return SetParametersResult(successful=False, reason=f'refused: {exc}')
        self._motion_values = values
        self.use_motion(motion)
        self.get_logger().info(f'next motion: {self.motion_text()}')
        return SetParametersResult(successful=True)

    def on_start_motion(self, _request, response):
        """Start the motion the parameters describe (refused while one is on)."""
        if self.playing:
            response.success = False
            response.message = f'{self.busy_text()}; call again once it has ended'
            return response
        self.begin_motion()
        response.success = True
        response.message = f'starting {self.motion_text()}'
        if self.waits():
            response.message += ', waiting for ' + self.start_gate.describe(self.graph_view())
        return response

    def begin_motion(self):
        """Play the motion from sample 0 once the subscribers are there."""
        self.playing = True
        self.next_index = 0
        self.start_ns = None
        self._wait_start = self.get_clock().now()
        self._next_check = 0.0
        if self.motion_service:
            self.get_logger().info(f'starting {self.motion_text()}')
        # A timer per motion: an idle node (motion_service) has no timer waking it up.
        self.timer = self.create_timer(1.0 / self.rate, self.on_timer)
        if self.waits():
            self.get_logger().info(f'waiting up to {self.subscriber_timeout} s for '
                                   + self.start_gate.describe(self.graph_view()))

    def offset_ns(self, index: int) -> int:
        """t_k in integer nanoseconds, exactly k / rate rounded to the nanosecond."""
        r = self._rate_fraction
        return (2 * index * 1_000_000_000 * r.denominator + r.numerator) // (2 * r.numerator)

    def waits(self) -> bool:
        """Tell whether a motion waits for listeners before its first sample."""
        return self.start_gate.waits() or self.whole_trajectory_publisher is not None

    def graph_view(self):
        """Read what the start gate needs of the graph now."""
        return read_graph_view(
            self, {'states': self.state_publisher, 'trajectory': self.trajectory_publisher},
            self.feedforward_topic, self.whole_trajectory_publisher)

    def whole_trajectory(self) -> JointTrajectory:
        """Return the motion as one JointTrajectory: points k = 0..N at t_k = k / rate."""
        offsets = [self.offset_ns(k) for k in range(self.last_index + 1)]
        q, qd, qdd = self.profile(offsets)
        trajectory = JointTrajectory(joint_names=self.joint_names)
        trajectory.points = [
            JointTrajectoryPoint(
                positions=q[k].tolist(), velocities=qd[k].tolist(),
                accelerations=qdd[k].tolist(),
                time_from_start=Duration(sec=o // 1_000_000_000, nanosec=o % 1_000_000_000))
            for k, o in enumerate(offsets)]
        return trajectory

    def on_timer(self):
        now = self.get_clock().now()
        if self.start_ns is None:
            check = None
            if self.waits():
                if time.monotonic() < self._next_check:
                    return
                # The graph is read at most every GRAPH_CHECK_PERIOD, whatever the rate.
                self._next_check = time.monotonic() + GRAPH_CHECK_PERIOD
                check = self.start_gate.check(self.graph_view())
            if check is not None and not check.ready:
                waited = now - self._wait_start
                if waited > RclDuration(seconds=self.subscriber_timeout):
                    self.get_logger().error(
                        f'timed out after {self.subscriber_timeout} s waiting for the '
                        f'listeners of the motion: {check.text()}')
                    self.stop_timer()
                    if self.motion_service:
                        self.get_logger().error('the motion was not played; call '
                                                f'{self.start_service.srv_name} again')
                    else:
                        self.exit_code = 1
                        self.done.set_result(False)
                return
            self.start_ns = now.nanoseconds
            if self.previous_last_ns is not None:
                # A listener (dynamics_node: max_gap) must see a new stream, not a jump.
                self.start_ns = max(self.start_ns, self.previous_last_ns
                                    + int(round(self.motion_gap * 1e9)))
            if check is not None:
                chain = (f'feedforward chain {", ".join(check.chain_nodes)} listening'
                         if check.chain_nodes else 'subscribers matched')
                self.get_logger().info(f'{chain}: starting the motion')
        elapsed_ns = now.nanoseconds - self.start_ns
        due = (elapsed_ns * self._rate_fraction.numerator
               // (1_000_000_000 * self._rate_fraction.denominator))
        if not self.hold_goal:
            due = min(due, self.last_index)
        if due >= self.next_index:
            if self.next_index == 0 and self.whole_trajectory_publisher is not None:
                self.whole_trajectory_publisher.publish(self.whole_trajectory())
                self.get_logger().info(
                    f'published the whole motion ({self.last_index + 1} points) on '
                    f'{self.whole_trajectory_publisher.topic_name}')
            self.publish_samples(self.next_index, due)
            self.next_index = due + 1
        if not self.hold_goal and self.next_index > self.last_index:
            self.finish()

    def publish_samples(self, first: int, last: int):
        """Publish samples first..last (inclusive) in order, computed in one vectorised call."""
        offsets = [self.offset_ns(k) for k in range(first, last + 1)]
        positions, velocities, accelerations = self.profile(offsets)
        for i, offset in enumerate(offsets):
            stamp = ns_to_time(self.start_ns + offset)
            q = positions[i].tolist()
            qd = velocities[i].tolist()
            state = JointState()
            state.header.stamp = stamp
            state.name = self.joint_names
            state.position = q
            state.velocity = qd
            self.state_publisher.publish(state)
            trajectory = JointTrajectory()
            trajectory.header.stamp = stamp
            trajectory.joint_names = self.joint_names
            trajectory.points = [JointTrajectoryPoint(
                positions=q, velocities=qd, accelerations=accelerations[i].tolist(),
                time_from_start=Duration(sec=0, nanosec=0))]
            self.trajectory_publisher.publish(trajectory)

    def stop_timer(self):
        """End the motion's timer; the node is idle again."""
        self.timer.cancel()
        self.destroy_timer(self.timer)
        self.timer = None
        self.playing = False

    def finish(self):
        self.stop_timer()
        self.previous_last_ns = self.start_ns + self.offset_ns(self.last_index)
        if self.motion_service:
            # The node stays up and DDS keeps resending what is not acknowledged yet; its
            # services must not wait for that (an acknowledgement can take a heartbeat).
            self.get_logger().info(f'published {self.last_index + 1} samples; done, waiting '
                                   f'for the next call of {self.start_service.srv_name}')
            return
        # About to exit: what is still in flight must not be lost with the process.
        self.wait_for_acknowledgements()
        self.get_logger().info(f'published {self.last_index + 1} samples; done')
        self.done.set_result(True)

    def wait_for_acknowledgements(self):
        """Wait (10 s at most) until every subscriber has acknowledged every sample."""
        for publisher in (self.state_publisher, self.trajectory_publisher,
                          self.whole_trajectory_publisher):
            if publisher is not None and not publisher.wait_for_all_acked(
                    RclDuration(seconds=10.0)):
                self.get_logger().warning(
                    f'not every subscriber of {publisher.topic_name} acknowledged the motion')


def main(args=None):
    return run_node(TrajectoryNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
