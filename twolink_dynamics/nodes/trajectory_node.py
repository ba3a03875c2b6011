"""trajectory_node: publishes the paper's bang-bang motion as joint setpoints."""

from fractions import Fraction

from builtin_interfaces.msg import Duration
from rclpy.duration import Duration as RclDuration
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.task import Future
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..model.bang_bang_profile import bang_bang_profile, sample_count
from ..model.motion import MotionError, resolve_motion
from ..ros.node_main import EXECUTORS, run_node
from ..ros.params import declare, declare_joint_names, ParameterError
from ..ros.qos import STREAM_QOS
from ..ros.stamps import ns_to_time


class TrajectoryNode(Node):
    """Publishes samples t_k = k / rate, k = 0..N, of eqs. (3.5)-(3.9), stamped start + t_k."""

    NODE_NAME = 'trajectory_node'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.joint_names = declare_joint_names(self, count=None)
        case = declare(self, 'case', '', 'paper case to run (fig05 ... fig36); explicit '
                       'start_positions, goal_positions and duration override its values')
        if case and len(self.joint_names) != 2:
            raise ParameterError(f"parameter 'case' is a motion of the paper's two joints, "
                                 f'but joint_names has {len(self.joint_names)}')
        start = declare(self, 'start_positions', Parameter.Type.DOUBLE_ARRAY,
                        'start position of each joint [rad or m]')
        goal = declare(self, 'goal_positions', Parameter.Type.DOUBLE_ARRAY,
                       'goal position of each joint [rad or m]')
        duration = declare(self, 'duration', 0.0, 'motion duration T [s]; 0: from a speed '
                           'or the case', 0.0, 1e6)
        average_speed = declare(self, 'average_speed', 0.0, 'average speed of the joint with '
                                'the largest travel [rad/s]; 0: unused', 0.0, 1e3)
        peak_speed = declare(self, 'peak_speed', 0.0, 'peak speed of the joint with the '
                             'largest travel [rad/s]; 0: unused', 0.0, 1e3)
        self.rate = declare(self, 'rate', 100.0, 'publish rate [Hz]', 0.1, 10000.0)
        self.wait_for_subscribers = declare(
            self, 'wait_for_subscribers', 1, 'start once joint_setpoints has this many '
            'matched subscriptions (default 1: the dynamics node)', 0, 1000)
        self.wait_for_trajectory_subscribers = declare(
            self, 'wait_for_trajectory_subscribers', 0, 'start once joint_setpoint_trajectory '
            'has this many matched subscriptions', 0, 1000)
        self.subscriber_timeout = declare(
            self, 'subscriber_timeout', 30.0, 'give up waiting for subscribers after [s]',
            0.0, 3600.0)
        self.hold_goal = declare(self, 'hold_goal', False, 'after the motion, keep '
                                 'publishing the goal at the rate instead of exiting')
        self.executor_kind = declare(self, 'executor', 'single_threaded',
                                     f'executor to spin with: one of {EXECUTORS}')
        self.whole_trajectory_topic = declare(
            self, 'whole_trajectory_topic', '', 'if set, also publish the whole motion once '
            'as one JointTrajectory here (every point with its time_from_start, stamp 0: '
            'start on receipt), e.g. /joint_trajectory_controller/joint_trajectory; the '
            'motion starts once it has a subscriber')
        self.case = case
        try:
            self.start, self.goal, self.duration = resolve_motion(
                case, start, goal, duration, average_speed, peak_speed, len(self.joint_names))
        except MotionError as exc:
            raise ParameterError(str(exc)) from None
        self.last_index = sample_count(self.duration, self.rate)
        self._rate_fraction = Fraction(self.rate).limit_denominator(1_000_000)

        self.state_publisher = self.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
        self.trajectory_publisher = self.create_publisher(
            JointTrajectory, 'joint_setpoint_trajectory', STREAM_QOS)
        self.whole_trajectory_publisher = (
            self.create_publisher(JointTrajectory, self.whole_trajectory_topic, STREAM_QOS)
            if self.whole_trajectory_topic else None)
        self.done = Future()
        self.exit_code = 0
        self.next_index = 0
        self.start_ns = None
        self._wait_start = self.get_clock().now()
        self.timer = self.create_timer(1.0 / self.rate, self.on_timer)
        self.get_logger().info(
            f'{case or "motion"}: {self.start} -> {self.goal} rad in {self.duration} s, '
            f'{self.last_index + 1} samples at {self.rate} Hz')
        if self.wait_for_subscribers or self.wait_for_trajectory_subscribers:
            self.get_logger().info(f'waiting up to {self.subscriber_timeout} s for '
                                   + self.subscribers_text(*self.wanted_subscribers()))

    def offset_ns(self, index: int) -> int:
        """t_k in integer nanoseconds, exactly k / rate rounded to the nanosecond."""
        r = self._rate_fraction
        return (2 * index * 1_000_000_000 * r.denominator + r.numerator) // (2 * r.numerator)

    def wanted_subscribers(self):
        """Return how many subscribers of joint_setpoints and of the trajectory it waits for."""
        return self.wait_for_subscribers, self.wait_for_trajectory_subscribers

    def matched_subscribers(self):
        """Return how many subscribers of joint_setpoints and of the trajectory are matched."""
        return (self.state_publisher.get_subscription_count(),
                self.trajectory_publisher.get_subscription_count())

    @staticmethod
    def subscribers_text(states: int, trajectories: int) -> str:
        """Say how many subscribers of each topic, in words for the log."""
        return (f'{states} subscriber(s) of joint_setpoints and {trajectories} of '
                'joint_setpoint_trajectory')

    def subscribers_ready(self) -> bool:
        return (self.state_publisher.get_subscription_count() >= self.wait_for_subscribers
                and self.trajectory_publisher.get_subscription_count()
                >= self.wait_for_trajectory_subscribers
                and (self.whole_trajectory_publisher is None
                     or self.whole_trajectory_publisher.get_subscription_count() >= 1))

    def whole_trajectory(self) -> JointTrajectory:
        """Return the motion as one JointTrajectory: points k = 0..N at t_k = k / rate."""
        offsets = [self.offset_ns(k) for k in range(self.last_index + 1)]
        motion = bang_bang_profile([o * 1e-9 for o in offsets], self.start, self.goal,
                                   self.duration)
        trajectory = JointTrajectory(joint_names=self.joint_names)
        trajectory.points = [
            JointTrajectoryPoint(
                positions=motion.q[k].tolist(), velocities=motion.qd[k].tolist(),
                accelerations=motion.qdd[k].tolist(),
                time_from_start=Duration(sec=o // 1_000_000_000, nanosec=o % 1_000_000_000))
            for k, o in enumerate(offsets)]
        return trajectory

    def on_timer(self):
        now = self.get_clock().now()
        if self.start_ns is None:
            if not self.subscribers_ready():
                waited = now - self._wait_start
                if waited > RclDuration(seconds=self.subscriber_timeout):
                    self.get_logger().error(
                        f'timed out after {self.subscriber_timeout} s waiting for '
                        + self.subscribers_text(*self.wanted_subscribers()) + '; have '
                        + self.subscribers_text(*self.matched_subscribers()))
                    self.exit_code = 1
                    self.done.set_result(False)
                return
            self.start_ns = now.nanoseconds
            if self.whole_trajectory_publisher is not None:
                self.whole_trajectory_publisher.publish(self.whole_trajectory())
                self.get_logger().info(
                    f'published the whole motion ({self.last_index + 1} points) on '
                    f'{self.whole_trajectory_publisher.topic_name}')
            if self.wait_for_subscribers or self.wait_for_trajectory_subscribers:
                self.get_logger().info(self.subscribers_text(*self.matched_subscribers())
                                       + ' matched: starting the motion')
        elapsed_ns = now.nanoseconds - self.start_ns
        due = (elapsed_ns * self._rate_fraction.numerator
               // (1_000_000_000 * self._rate_fraction.denominator))
        if not self.hold_goal:
            due = min(due, self.last_index)
        if due >= self.next_index:
            self.publish_samples(self.next_index, due)
            self.next_index = due + 1
        if not self.hold_goal and self.next_index > self.last_index:
            self.finish()

    def publish_samples(self, first: int, last: int):
        """Publish samples first..last (inclusive) in order, computed in one vectorised call."""
        offsets = [self.offset_ns(k) for k in range(first, last + 1)]
        motion = bang_bang_profile([o * 1e-9 for o in offsets], self.start, self.goal,
                                   self.duration)
        for i, offset in enumerate(offsets):
            stamp = ns_to_time(self.start_ns + offset)
            q = motion.q[i].tolist()
            qd = motion.qd[i].tolist()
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
                positions=q, velocities=qd, accelerations=motion.qdd[i].tolist(),
                time_from_start=Duration(sec=0, nanosec=0))]
            self.trajectory_publisher.publish(trajectory)

    def finish(self):
        self.timer.cancel()
        for publisher in (self.state_publisher, self.trajectory_publisher,
                          self.whole_trajectory_publisher):
            if publisher is not None and not publisher.wait_for_all_acked(
                    RclDuration(seconds=10.0)):
                self.get_logger().warning(
                    f'not every subscriber of {publisher.topic_name} acknowledged the motion')
        self.get_logger().info(f'published {self.last_index + 1} samples; done')
        self.done.set_result(True)


def main(args=None):
    return run_node(TrajectoryNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
