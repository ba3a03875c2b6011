"""
effort_controller: PD on the /joint_states error plus torque feedforward, as effort commands.

Each /joint_states message produces one command (a JointState with the efforts, stamped like
the state; optionally also a Float64MultiArray for ros2_control's forward_command_controller).
The law and the matching of setpoints and feedforward by stamp live in
:mod:`twolink_dynamics.control.pd_feedforward`. When setpoints or feedforward stop arriving
the arm is held with zero feedforward and an error says which input stopped; when
/joint_states stops (wall clock, ``feedback_timeout``), one zero command is sent.

For a simulated arm in lockstep (sim_arm waits for the answer to each state),
``wait_for_inputs`` makes the controller answer a joint state only once its setpoint and
feedforward are fresh, waiting at most ``input_wait_timeout`` (wall clock): simulated time
then never runs ahead of the setpoint and feedforward pipeline, however slow the processes
are. Without a setpoint stamped at or before the state (before the first one) nothing is
waited for; after a timeout the arm is held as usual and the next states are answered at
once until the inputs are fresh again. A real arm cannot wait, so it is off by default.

A setpoint or feedforward input with two or more publishers is ignored, and its samples so
far are dropped, until one publisher is left: two interleaved streams are no trajectory.
The arm is held meanwhile, and the error names the publishers.
"""

import math

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..control.pd_feedforward import EffortController
from ..model.setpoint_stream import joint_indices, pick, Rejected
from ..ros.node_main import run_node
from ..ros.params import declare_parameters, per_joint
from ..ros.qos import STREAM_QOS
from ..ros.single_publisher import SinglePublisherGuard
from ..ros.stamps import stamp_to_ns
from ..ros.throttled_log import ThrottledLog

FEEDFORWARD_USED_TOPIC = 'effort_controller/feedforward_used'
#: Gains of every joint when kp or kd is not given.
DEFAULT_KP, DEFAULT_KD = 100.0, 10.0


class EffortControllerNode(Node):
    """Tracks joint_setpoints with PD + feedforward_effort, publishes the effort command."""

    NODE_NAME = 'effort_controller'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        parameters = declare_parameters(self)
        self.joint_names = list(parameters['joint_names'])
        n = len(self.joint_names)
        kp = per_joint(parameters, 'kp', n, DEFAULT_KP)
        kd = per_joint(parameters, 'kd', n, DEFAULT_KD)
        use_feedforward = parameters['use_feedforward']
        max_age = parameters['max_age']
        self.feedback_timeout = parameters['feedback_timeout']
        command_topic = parameters['command_topic']
        array_topic = parameters['command_array_topic']
        self.wait_for_inputs = parameters['wait_for_inputs']
        self.input_wait_timeout = parameters['input_wait_timeout']
        log_period = parameters['error_log_period']
        self.executor_kind = parameters['executor']
        self.errors = ThrottledLog(self.get_logger(), log_period)
        self.controller = EffortController(kp, kd, use_feedforward, max_age,
                                           on_event=self.on_event, n=n)
        self.zero = (0.0,) * n
        self.command_publisher = self.create_publisher(JointState, command_topic, STREAM_QOS)
        self.array_publisher = (self.create_publisher(Float64MultiArray, array_topic, STREAM_QOS)
                                if array_topic else None)
        self.feedforward_publisher = self.create_publisher(
            JointState, FEEDFORWARD_USED_TOPIC, STREAM_QOS)
        self.input_guards = {   # a second publisher drops the samples held of that input
            topic: SinglePublisherGuard(
                self, self.create_subscription(JointState, topic, callback, STREAM_QOS),
                'its samples are ignored, and the arm is held, until one is left',
                on_conflict=samples.clear)
            for topic, callback, samples in (
                ('joint_setpoints', self.on_setpoint, self.controller.setpoints),
                ('feedforward_effort', self.on_feedforward, self.controller.feedforwards))}
        self.create_subscription(JointState, '/joint_states', self.on_joint_state, STREAM_QOS)
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.last_state_wall = None
        self.feedback_lost = False
        self.pending = None          # (header, stamp_ns, q, qd) of the newest state, unanswered
        self.gave_up_waiting = False
        if self.wait_for_inputs:
            self.input_timer = self.create_timer(0.01, self.check_pending, clock=self.steady)
        if self.feedback_timeout > 0.0:
            self.watchdog = self.create_timer(min(0.05, self.feedback_timeout / 2),
                                              self.check_feedback, clock=self.steady)
        self.get_logger().info(
            f'{n} joints {self.joint_names}: PD kp={list(kp)} kd={list(kd)}, feedforward '
            f'{"on" if use_feedforward else "off"}, '
            f'max_age {max_age} s; commands on {self.command_publisher.topic_name}' + (
                f'; waits up to {self.input_wait_timeout} s for fresh inputs'
                if self.wait_for_inputs else ''))

    def on_event(self, state, text):
        if state == 'tracking':
            self.get_logger().info(text)
        else:
            self.get_logger().error(f'[{state}] {text}')

    def _read(self, msg, fields, topic):
        try:
            indices = joint_indices(msg.name, self.joint_names)
            return [pick(getattr(msg, f), indices, f, len(msg.name)) for f in fields]
        except Rejected as exc:
            self.errors.error(f'{topic}:{exc.reason}', f'ignored a message on {topic}: {exc}')
            return None

    def on_setpoint(self, msg: JointState):
        values = self._read(msg, ('position', 'velocity'), 'joint_setpoints')
        if values is not None and self.input_guards['joint_setpoints'].check():
            self.controller.add_setpoint(stamp_to_ns(msg.header.stamp), *values)
            self.answer_pending_if_ready()

    def on_feedforward(self, msg: JointState):
        values = self._read(msg, ('effort',), 'feedforward_effort')
        if values is not None and self.input_guards['feedforward_effort'].check():
            self.controller.add_feedforward(stamp_to_ns(msg.header.stamp), values[0])
            self.answer_pending_if_ready()

    def on_joint_state(self, msg: JointState):
        values = self._read(msg, ('position', 'velocity'), '/joint_states')
        if values is None:
            return
        self.last_state_wall = self.steady.now().nanoseconds
        if self.feedback_lost:
            self.feedback_lost = False
            self.get_logger().info('/joint_states arrive again')
        if self.pending is not None:
            # The arm did not wait for the answer (sim_arm free-running): answer it as it is.
            self.answer_pending()
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if self.wait_for_inputs:
            state = self.controller.input_state(stamp_ns)
            if state == 'tracking':
                self.gave_up_waiting = False
            # With no setpoint stamped at or before the state, none will come: do not wait.
            elif state != 'no_setpoint' and not self.gave_up_waiting:
                self.pending = (msg.header, stamp_ns, *values)
                return
        self.answer(msg.header, stamp_ns, *values)

    def answer_pending(self):
        pending, self.pending = self.pending, None
        self.answer(*pending)

    def answer_pending_if_ready(self):
        if self.pending is not None and (
                self.controller.input_state(self.pending[1]) == 'tracking'):
            self.answer_pending()

    def check_pending(self):
        if self.pending is None:
            return
        # The pending state is always the newest one received.
        waited = (self.steady.now().nanoseconds - self.last_state_wall) * 1e-9
        if waited > self.input_wait_timeout:
            state = self.controller.input_state(self.pending[1])
            self.get_logger().error(
                f'[input_wait] waited {waited:.3f} s for fresh inputs ({state}) to answer the '
                f'joint state at t = {self.pending[1] * 1e-9:.3f} s: holding the arm and '
                'answering at once until the inputs are fresh again')
            self.gave_up_waiting = True
            self.answer_pending()

    def answer(self, header, stamp_ns, q, qd):
        """Publish the command for the joint state stamped ``stamp_ns``."""
        command = self.controller.update(stamp_ns, q, qd)
        if not all(math.isfinite(v) for v in command.effort):
            self.errors.error('non_finite_effort', f'effort {command.effort} is not finite: '
                              'sending zero')
            command = command._replace(effort=self.zero)
        self.publish(header, command.effort, command.feedforward)

    def publish(self, header, effort, feedforward):
        out = JointState()
        out.header = header
        out.name = self.joint_names
        out.effort = [float(v) for v in effort]
        self.command_publisher.publish(out)
        if self.array_publisher is not None:
            self.array_publisher.publish(Float64MultiArray(data=out.effort))
        used = JointState()
        used.header = header
        used.name = self.joint_names
        used.effort = [float(v) for v in feedforward]
        self.feedforward_publisher.publish(used)

    def check_feedback(self):
        if self.last_state_wall is None or self.feedback_lost or self.pending is not None:
            return
        silent = (self.steady.now().nanoseconds - self.last_state_wall) * 1e-9
        if silent > self.feedback_timeout:
            self.feedback_lost = True
            self.get_logger().error(
                f'[no_feedback] /joint_states stopped arriving ({silent:.2f} s): sent a zero '
                'effort command')
            header = JointState().header
            header.stamp = self.get_clock().now().to_msg()
            self.publish(header, self.zero, self.zero)


def main(args=None):
    return run_node(EffortControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
