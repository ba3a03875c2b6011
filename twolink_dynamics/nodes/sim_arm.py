"""
sim_arm: an arm simulated in MuJoCo from its URDF, on the ROS graph with its own /clock.

The robot is chosen as for dynamics_node (:mod:`twolink_dynamics.ros.robot_model`):
``robot_description_file``, ``robot_description`` or ``robot_description_topic`` (a URDF;
``joint_names`` the simulated joints, the others welded at ``locked_positions``; from the
topic the arm is built, and the simulation starts, when the first usable URDF arrives), or
none of them: the paper's arm from the robot parameters, built from the URDF write_urdf
generates. Per-joint parameters (initial
state, friction, armature) take one value per joint of ``joint_names``.

The node owns simulated time. Each step advances it by exactly ``1 / rate`` (the time after
step k is k / rate, in integer nanoseconds), whatever the wall clock does, and then publishes
``/clock`` and ``/joint_states`` stamped with that time. In lockstep (the default) step k+1
runs only once an effort command answers the state of step k (a JointState command stamped
at or after it, or any Float64MultiArray received after it), so the command computed from
state k is the one applied during step k, however slow the processes are. A steady (wall)
timer paces the steps at ``real_time_factor`` times real time at most (0: back to back).
The effort applied during a step is the newest command received before it (held).
"""

import math

import mujoco
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from ..model.urdf_model import RobotDescriptionError
from ..ros.node_main import run_node
from ..ros.params import declare_parameters, ParameterError, per_joint
from ..ros.qos import STREAM_QOS
from ..ros.robot_model import RobotModelSource
from ..ros.throttled_log import ThrottledLog
from ..sim.mujoco_model import SimArm, SimOptions

CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: At most this many steps per timer tick when the wall clock ran ahead (then it slips).
MAX_CATCH_UP = 20
BAD_STATE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                      mujoco.mjtWarning.mjWARN_BADQPOS)


class SimArmNode(Node):
    """Steps the MuJoCo arm, applies effort commands, publishes /clock and /joint_states."""

    NODE_NAME = 'sim_arm'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        if self.get_parameter('use_sim_time').value:
            raise ParameterError("parameter 'use_sim_time' must be false: sim_arm publishes "
                                 '/clock itself')
        self.parameters = declare_parameters(self)
        self.source = RobotModelSource(self)
        self.rate = self.parameters['rate']
        self.real_time_factor = self.parameters['real_time_factor']
        self.command_type = self.parameters['command_type']
        self.command_timeout = self.parameters['command_timeout']
        self.wait_for_command = self.parameters['wait_for_command']
        self.lockstep = self.parameters['lockstep']
        self.lockstep_timeout = self.parameters['lockstep_timeout']
        self.executor_kind = self.parameters['executor']
        self.step_ns = int(round(1e9 / self.rate))
        self.errors = ThrottledLog(self.get_logger(), self.parameters['error_log_period'])
        self.arm = None
        # The arm is built now from a file or string, or once the URDF comes on
        # robot_description_topic (then a URDF MuJoCo cannot build is logged, and it waits on).
        self.source.start(self.build)

    def build(self, model):
        """Build the MuJoCo arm of ``model`` and start stepping; ParameterError if it cannot."""
        parameters = self.parameters
        self.joint_names = list(model.joint_names)
        n = len(self.joint_names)
        q0, qd0, viscous, coulomb, armature = (per_joint(parameters, name, n) for name in (
            'initial_positions', 'initial_velocities', 'viscous_friction', 'coulomb_friction',
            'armature'))
        noise = [parameters['position_noise'], parameters['velocity_noise']]
        options = SimOptions(viscous_friction=viscous, coulomb_friction=coulomb,
                             armature=armature,
                             extra_payload_mass=float(parameters['extra_payload_mass']),
                             extra_payload_offset=tuple(parameters['extra_payload_offset'] or ()),
                             payload_link=parameters['payload_link'],
                             mass_scale=float(parameters['mass_scale']),
                             timestep=1.0 / self.rate, integrator=parameters['integrator'])
        text = self.source.received_text if self.source.subscription else self.urdf_text()
        try:
            arm = SimArm(model, options, q0=q0, qd0=qd0, noise_std=noise,
                         seed=parameters['noise_seed'], urdf_text=text)
        except (RobotDescriptionError, ValueError) as exc:
            raise ParameterError(f'cannot build the MuJoCo model: {exc}') from None
        self.arm = arm
        self.zero = (0.0,) * n
        self.command = self.zero
        self.command_step = None
        self.applied = self.zero
        self.commands_received = 0
        self.commands_rejected = 0
        self.timed_out = False
        self.answered = False
        self.free_running = False
        self._published_at = 0
        self._warnings = 0

        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.clock_publisher = self.create_publisher(ClockMsg, '/clock', CLOCK_QOS)
        self.state_publisher = self.create_publisher(JointState, '/joint_states', STREAM_QOS)
        command_topic = parameters['command_topic']
        if self.command_type == 'joint_state':
            self.subscription = self.create_subscription(
                JointState, command_topic, self.on_joint_state_command, STREAM_QOS)
        else:
            self.subscription = self.create_subscription(
                Float64MultiArray, command_topic, self.on_array_command, STREAM_QOS)
        self._pace_start = None
        self._pace_steps = 0
        period = 1e-4 if self.real_time_factor == 0.0 else min(
            0.001, 1.0 / (self.rate * self.real_time_factor))
        self.timer = self.create_timer(period, self.on_timer, clock=self.steady)
        self.get_logger().info(
            f'simulating {model.describe()} with {options} at {self.rate} Hz, real-time factor '
            f'{self.real_time_factor}; commands on {self.subscription.topic_name} '
            f'({self.command_type})')
        self.publish_state()

    def urdf_text(self):
        """Return the URDF text the parameters name, or None for the paper's arm."""
        text = self.get_parameter('robot_description').value
        path = self.get_parameter('robot_description_file').value
        if text or not path:
            return text or None
        with open(path, 'r', encoding='utf-8') as stream:   # read before by the model
            return stream.read()

    # Commands ---------------------------------------------------------------------------------
    def reject(self, reason, text):
        self.commands_rejected += 1
        self.errors.error(reason, f'ignored effort command: {text}')

    def accept(self, effort, stamp_ns=None):
        if len(effort) != len(self.zero) or not all(math.isfinite(v) for v in effort):
            self.reject('bad_effort', f'need {len(self.zero)} finite efforts, got '
                        f'{list(effort)}')
            return
        self.command = tuple(float(v) for v in effort)
        self.command_step = self.arm.steps
        self.commands_received += 1
        if self.timed_out:
            self.timed_out = False
            self.get_logger().info('effort commands arrive again')
        if stamp_ns is None or stamp_ns == 0 or stamp_ns >= self.arm.steps * self.step_ns:
            self.answered = True
            if self.free_running:
                self.free_running = False
                self.get_logger().info('effort commands answer the states again: lockstep')
        self.try_step()

    def on_joint_state_command(self, msg: JointState):
        effort = list(msg.effort)
        if msg.name:
            if len(msg.name) != len(effort):
                self.reject('length_mismatch', f'{len(msg.name)} names, {len(effort)} efforts')
                return
            index = {name: i for i, name in enumerate(msg.name)}
            missing = [j for j in self.joint_names if j not in index]
            if missing or len(index) != len(msg.name):
                self.reject('bad_names', f'names {list(msg.name)} (need {self.joint_names})')
                return
            effort = [effort[index[j]] for j in self.joint_names]
        stamp = msg.header.stamp
        self.accept(effort, stamp.sec * 1_000_000_000 + stamp.nanosec)

    def on_array_command(self, msg: Float64MultiArray):
        self.accept(list(msg.data))

    # Stepping ---------------------------------------------------------------------------------
    def effort_for_step(self):
        if self.command_step is None:
            return self.zero
        if self.command_timeout > 0.0 and (
                (self.arm.steps - self.command_step) * self.step_ns * 1e-9
                > self.command_timeout):
            if not self.timed_out:
                self.timed_out = True
                self.get_logger().error(
                    f'no effort command for {self.command_timeout} s of simulated time on '
                    f'{self.subscription.topic_name}: applying zero effort')
            return self.zero
        return self.command

    def may_step(self, now):
        """Tell whether the next step may run now (first command, lockstep, pacing)."""
        if self.command_step is None and self.wait_for_command:
            return False
        if self.lockstep and not self.answered and not self.free_running:
            if (self.lockstep_timeout > 0.0 and self.command_step is not None
                    and now - self._published_at > self.lockstep_timeout * 1e9):
                self.free_running = True
                self.get_logger().error(
                    f'no effort command answered the state at t = '
                    f'{self.arm.time:.3f} s within {self.lockstep_timeout} s (wall): stepping '
                    'without waiting until commands answer again')
            else:
                return False
        if self.real_time_factor == 0.0:
            return True
        if self._pace_start is None:
            self._pace_start = now
        allowed = int((now - self._pace_start) * self.real_time_factor // self.step_ns)
        if allowed - self._pace_steps > MAX_CATCH_UP:
            self._pace_steps = allowed - MAX_CATCH_UP   # slip: the wall clock ran ahead
        return self._pace_steps < allowed

    def try_step(self):
        """Run every step that may run now, publishing the state after each."""
        for _ in range(MAX_CATCH_UP):
            if not self.may_step(self.steady.now().nanoseconds):
                return
            self.applied = self.effort_for_step()
            self.arm.step(self.applied)
            self._pace_steps += 1
            warnings = sum(self.arm.data.warning[w].number for w in BAD_STATE_WARNINGS)
            if warnings != self._warnings:
                self._warnings = warnings
                self.get_logger().error(
                    f'the simulation diverged at t = {self.arm.time:.3f} s (MuJoCo reset the '
                    'arm to q = 0 at rest); check the effort commands and gains')
            self.publish_state()

    def on_timer(self):
        now = self.steady.now().nanoseconds
        if self.command_step is None and self.wait_for_command:
            if now - self._published_at > 100_000_000:
                self.publish_state()
            return
        self.try_step()

    def publish_state(self):
        ns = self.arm.steps * self.step_ns
        stamp = ClockMsg().clock
        stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        self.clock_publisher.publish(ClockMsg(clock=stamp))
        q, qd = self.arm.measure()
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = self.joint_names
        msg.position = [float(v) for v in q]
        msg.velocity = [float(v) for v in qd]
        msg.effort = [float(v) for v in self.applied]
        self.state_publisher.publish(msg)
        self.answered = False
        self._published_at = self.steady.now().nanoseconds


def main(args=None):
    return run_node(SimArmNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
