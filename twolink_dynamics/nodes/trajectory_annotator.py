"""
trajectory_annotator: whole JointTrajectory in, the same with effort = TOTAL out, for JTC.

Every trajectory on ``input_topic`` (e.g. from a planner) is checked, optionally resampled,
and published on ``output_topic`` (default joint_trajectory_controller's
``/joint_trajectory_controller/joint_trajectory``) with accelerations filled in and the
feedforward TOTAL as effort at every point (model/trajectory_annotation.py).  The same points
with effort = ACC, CENT, COR or GRV go to ``~/acc``, ``~/cent``, ``~/cor`` and ``~/grv``,
under the annotator's own name, so the controller's namespace holds only what it reads.
A trajectory that cannot be used is one error line, is not published, and is counted per
reason on ``/diagnostics``.
"""

import math
import time

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..interface import ns_to_sec_nanosec, stamp_to_ns
from ..model.trajectory_annotation import (annotate, REASONS, trajectory_arrays,
                                           TrajectoryRejected)
from ..ros.node_main import run_node
from ..ros.params import declare_parameters, ParameterError
from ..ros.qos import DIAGNOSTICS_QOS
from ..ros.robot_model import other_publishers, RobotModelSource
from ..ros.throttled_log import ThrottledLog

#: The parts published besides TOTAL, each on ~/<part>.
DIAGNOSTIC_PARTS = ('acc', 'cent', 'cor', 'grv')
#: Reliable, volatile, keep last 10 (rclcpp's and rclpy's default): a reliable writer
#: matches JTC's reader (rclcpp::SystemDefaultsQoS, best effort on Fast DDS) and every
#: reliable or best-effort reader; the input takes every reliable writer, e.g. ros2 topic pub.
TRAJECTORY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                            reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)
#: Smallest resample_period other than 0 [s].
MIN_RESAMPLE_PERIOD = 1e-4


def trajectory_message(header, annotation, effort) -> JointTrajectory:
    """Build the JointTrajectory of ``annotation`` with ``effort`` (N, n) at its points."""
    msg = JointTrajectory(header=header, joint_names=list(annotation.joint_names))
    positions = annotation.positions.tolist()
    velocities = (None if annotation.velocities is None else annotation.velocities.tolist())
    accelerations = (None if annotation.accelerations is None
                     else annotation.accelerations.tolist())
    efforts = effort.tolist()
    points = []
    for k, t in enumerate(annotation.times_ns.tolist()):
        sec, nanosec = ns_to_sec_nanosec(t)
        point = JointTrajectoryPoint(positions=positions[k], effort=efforts[k],
                                     time_from_start=Duration(sec=sec, nanosec=nanosec))
        if velocities is not None:
            point.velocities = velocities[k]
        if accelerations is not None:
            point.accelerations = accelerations[k]
        points.append(point)
    msg.points = points
    return msg


class TrajectoryAnnotator(Node):
    """Puts the model's feedforward into every point of whole joint trajectories."""

    NODE_NAME = 'trajectory_annotator'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare_parameters(self)
        self.robot = RobotModelSource(self)
        self.executor_kind = self.params.executor
        if 0.0 < self.params.resample_period < MIN_RESAMPLE_PERIOD:
            raise ParameterError(f"parameter 'resample_period' must be 0 or at least "
                                 f'{MIN_RESAMPLE_PERIOD} s, got {self.params.resample_period}')
        self.max_effort_error = self.params.max_effort_error or math.inf

        self.model = None
        self.errors = ThrottledLog(self.get_logger(), self.params.error_log_period)
        self.accepted = 0
        self.rejected = dict.fromkeys(REASONS + ('no_output_subscriber',), 0)
        self.last = {}
        self.output_publisher = self.create_publisher(JointTrajectory, self.params.output_topic,
                                                      TRAJECTORY_QOS)
        self.part_publishers = {
            part: self.create_publisher(JointTrajectory, f'~/{part}', TRAJECTORY_QOS)
            for part in DIAGNOSTIC_PARTS}
        self.diagnostics_publisher = self.create_publisher(
            DiagnosticArray, '/diagnostics', DIAGNOSTICS_QOS)
        self.subscription = None
        self.diagnostics_timer = self.create_timer(self.params.diagnostics_period,
                                                   self.publish_diagnostics)
        self.robot.start(self.use_model)

    def use_model(self, model):
        """Annotate with ``model`` from now on and open the input."""
        self.model = model
        self.subscription = self.create_subscription(
            JointTrajectory, self.params.input_topic, self.on_trajectory, TRAJECTORY_QOS)
        period = self.params.resample_period
        resampling = f'resampled every {period:g} s' if period else 'on their own points'
        self.get_logger().info(
            f'annotating trajectories of joints {list(model.joint_names)} from '
            f'{self.subscription.topic_name} ({resampling}) to '
            f'{self.output_publisher.topic_name}, parts on '
            f'{self.get_fully_qualified_name()}/{{acc,cent,cor,grv}}, with {model.describe()}')

    def on_trajectory(self, msg: JointTrajectory):
        """Check, annotate and publish one trajectory, or refuse it with one line."""
        started = time.monotonic()
        points = msg.points
        try:
            arrays = trajectory_arrays(
                msg.joint_names, [stamp_to_ns(p.time_from_start) for p in points],
                [p.positions for p in points], [p.velocities for p in points],
                [p.accelerations for p in points], self.model.joint_names)
            annotation = annotate(arrays, self.model, self.params.resample_period,
                                  self.max_effort_error)
        except TrajectoryRejected as exc:
            self.reject(exc.reason, msg, str(exc))
            return
        if self.output_publisher.get_subscription_count() == 0:
            self.reject('no_output_subscriber', msg, f'{self.output_publisher.topic_name} has '
                        'no subscriber (is the controller active?)')
            return
        self.output_publisher.publish(
            trajectory_message(msg.header, annotation, annotation.parts['total']))
        for part, publisher in self.part_publishers.items():
            if publisher.get_subscription_count():
                publisher.publish(trajectory_message(msg.header, annotation,
                                                     annotation.parts[part]))
        self.accepted += 1
        error = annotation.effort_error
        span_ns = int(annotation.times_ns[-1] - annotation.times_ns[0])
        self.last = {'points_in': annotation.input_points,
                     'points_out': int(annotation.times_ns.size),
                     'duration_s': f'{span_ns * 1e-9:.9g}',
                     'effort_error_bound': f'{float(error.max()):.6g}'}
        per_joint = ', '.join(f'{name} {value:.3g}'
                              for name, value in zip(annotation.joint_names, error))
        self.get_logger().info(
            f'published {annotation.times_ns.size} points ({annotation.input_points} in) over '
            f'{self.last["duration_s"]} s on {self.output_publisher.topic_name}; linear effort '
            f"within {per_joint} N m of the exact feedforward on JTC's path"
            + ('; ends at rest: last effort is the holding torque' if annotation.rest_at_end
               else '') + f' ({(time.monotonic() - started) * 1e3:.1f} ms)')

    def reject(self, reason: str, msg: JointTrajectory, text: str):
        """Count a refused trajectory and log one line (at most one per reason and period)."""
        self.rejected[reason] += 1
        self.errors.error(reason, f'refused trajectory of {len(msg.points)} point(s) stamped '
                          f'{stamp_to_ns(msg.header.stamp)} ns: {text}; nothing published')

    def other_output_publishers(self):
        """Return the other nodes publishing the output topic, as 'ns/name' strings."""
        return other_publishers(self, self.output_publisher.topic_name)

    def publish_diagnostics(self):
        """Publish the counts, the input's publishers and the last trajectory's bound."""
        rejected = sum(self.rejected.values())
        publishers = 0 if self.subscription is None else self.subscription.get_publisher_count()
        subscribers = self.output_publisher.get_subscription_count()
        rivals = self.other_output_publishers()
        status = DiagnosticStatus(name=f'{self.get_name()}: trajectory input',
                                  hardware_id=self.get_fully_qualified_name())
        text = f'{self.accepted} accepted, {rejected} rejected'
        status.level = DiagnosticStatus.WARN if rejected else DiagnosticStatus.OK
        if self.model is None:
            status.level = DiagnosticStatus.ERROR if self.robot.error else DiagnosticStatus.OK
            text = self.robot.waiting_text()
        else:
            if self.last:
                text += (f'; last: {self.last["points_out"]} points, linear effort within '
                         f'{self.last["effort_error_bound"]} N m')
            if publishers > 1:
                status.level = DiagnosticStatus.WARN
                text += (f'; {publishers} publishers on {self.subscription.topic_name}: the '
                         'controller runs whichever trajectory came last')
            if rivals:
                status.level = DiagnosticStatus.WARN
                text += (f'; {", ".join(rivals)} also publish {self.output_publisher.topic_name}'
                         ': their trajectories carry no feedforward from this node')
            if not subscribers:
                status.level = DiagnosticStatus.WARN
                text += f'; no subscriber on {self.output_publisher.topic_name}'
        status.message = text
        values = {'accepted': self.accepted, 'rejected': rejected, 'publishers': publishers,
                  'output_subscribers': subscribers, 'output_publishers': len(rivals) + 1,
                  'part_subscribers': min(p.get_subscription_count()
                                          for p in self.part_publishers.values())}
        values.update({f'rejected.{reason}': n for reason, n in self.rejected.items()})
        values.update({f'last.{key}': value for key, value in self.last.items()})
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diagnostics_publisher.publish(array)


def main(args=None):
    return run_node(TrajectoryAnnotator, args)


if __name__ == '__main__':
    raise SystemExit(main())
