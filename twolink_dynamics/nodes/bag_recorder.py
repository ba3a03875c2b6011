"""
bag_recorder: records topics to a rosbag2 bag (MCAP or sqlite3), as ``ros2 bag record`` does.

Every message is kept as the serialized bytes received (no decode), stamped with the
node's clock at reception. The run's parameters (robot, case) go into the bag's metadata.
"""

import json

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ..bag.typestore import BagError
from ..bag.writer import BagWriter
from ..ros.message_types import message_class, qos_to_yaml
from ..ros.node_main import EXECUTORS, run_draining_node
from ..ros.params import declare, ParameterError
from ..ros.qos import STREAM_DEPTH

DEFAULT_TOPICS = [
    'joint_setpoints', 'joint_setpoint_trajectory', 'feedforward_effort',
    'feedforward_effort/acc', 'feedforward_effort/cent', 'feedforward_effort/cor',
    'feedforward_effort/grv', '/diagnostics',
]
OWN_PARAMETERS = {'topics', 'output', 'storage', 'overwrite', 'flush_period', 'executor',
                  'use_sim_time', 'discovery_period', 'start_type_description_service'}


class BagRecorder(Node):
    """Subscribes (raw) to ``topics`` once they appear in the graph and writes a bag."""

    NODE_NAME = 'bag_recorder'

    def __init__(self):
        super().__init__(self.NODE_NAME, allow_undeclared_parameters=True,
                         automatically_declare_parameters_from_overrides=True)
        self.topic_names = [self.resolve_topic_name(t) for t in self._own(
            'topics', DEFAULT_TOPICS, 'topics to record (types are discovered)')]
        output = self._own('output', '', 'bag directory to write (required)')
        storage = self._own('storage', 'mcap', 'mcap (default, as Jazzy) or sqlite3')
        overwrite = self._own('overwrite', False, 'replace a bag already at output')
        flush_period = self._own('flush_period', 0.5, 'write to disk at least this often [s]')
        discovery = self._own('discovery_period', 0.1, 'look for new topics this often [s]')
        self.executor_kind = self._own('executor', 'single_threaded',
                                       f'executor to spin with: one of {EXECUTORS}')
        if not output:
            raise ParameterError("parameter 'output' (the bag directory) must be set")
        if storage not in ('mcap', 'sqlite3'):
            raise ParameterError(f"parameter 'storage' must be mcap or sqlite3, got {storage!r}")
        if not 0.0 < flush_period <= 10.0:
            raise ParameterError(f"parameter 'flush_period' must be in (0, 10] s, got "
                                 f'{flush_period!r}')
        try:
            self.writer = BagWriter(output, storage=storage, overwrite=overwrite,
                                    custom_data=self.run_parameters(),
                                    flush_interval=flush_period)
        except BagError as exc:
            raise ParameterError(str(exc)) from None
        self.output = output
        self.received = {}
        self.failed = None
        self.done = None
        self.exit_code = 0
        self.flush_timer = self.create_timer(flush_period, self.flush)
        self.discovery_timer = self.create_timer(discovery, self.discover)
        self.get_logger().info(f'recording {self.topic_names} to {output} ({storage})')
        self.discover()

    def _own(self, name, default, description):
        if self.has_parameter(name):
            value = self.get_parameter(name).value
            if type(value) is not type(default) and not (
                    isinstance(default, float) and isinstance(value, int)):
                raise ParameterError(f'parameter {name!r} must be a {type(default).__name__}, '
                                     f'got {value!r}')
            return type(default)(value) if isinstance(default, float) else value
        return declare(self, name, default, description)

    def run_parameters(self):
        """Every parameter the recorder was given that is not its own: robot, case, rate."""
        values = {}
        for name in sorted(self.list_parameters([], 0).names):
            if name in OWN_PARAMETERS or name.startswith('qos_overrides'):
                continue
            values[name] = self.get_parameter(name).value
        return {'twolink_dynamics.parameters': json.dumps(values, sort_keys=True),
                'twolink_dynamics.recorder': 'twolink_dynamics bag_recorder'}

    def discover(self):
        """Subscribe to every wanted topic that now has a publisher."""
        types = dict(self.get_topic_names_and_types())
        for topic in self.topic_names:
            if topic in self.received or topic not in types:
                continue
            type_name = types[topic][0]
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            try:
                msg_class = message_class(type_name)
                self.writer.add_topic(topic, type_name,
                                      qos_to_yaml([p.qos_profile for p in publishers]))
            except (ValueError, BagError) as exc:
                self.get_logger().error(f'cannot record {topic}: {exc}')
                self.received[topic] = 0
                continue
            reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                           for p in publishers)
            latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in publishers)
            # Keep all (reliable): a recorder that falls behind makes the writers resend
            # instead of dropping what its queue could not hold.
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL if reliable else HistoryPolicy.KEEP_LAST,
                depth=STREAM_DEPTH,
                reliability=ReliabilityPolicy.RELIABLE if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                else DurabilityPolicy.VOLATILE)
            self.received[topic] = 0
            self.create_subscription(msg_class, topic, self._writer_for(topic), qos, raw=True)
            self.get_logger().info(f'subscribed to {topic} [{type_name}]')
        if all(t in self.received for t in self.topic_names):
            self.discovery_timer.cancel()

    def _writer_for(self, topic):
        clock = self.get_clock()

        def write(raw):
            self.received[topic] += 1
            if self.failed is not None:
                return
            try:
                self.writer.write(topic, clock.now().nanoseconds, raw)
            except BagError as exc:
                self.fail(exc)
        return write

    def activity(self):
        """Return the number of messages received so far (for draining at shutdown)."""
        return sum(self.received.values())

    def flush(self):
        if self.failed is None:
            try:
                self.writer.flush()
            except BagError as exc:
                self.fail(exc)

    def fail(self, exc):
        self.failed = exc
        self.exit_code = 1
        self.get_logger().error(f'recording stopped: {exc}')

    def close(self):
        """Close the bag cleanly (also on SIGINT/SIGTERM) and log the counts."""
        try:
            self.writer.close()
        except BagError as exc:
            self.get_logger().error(f'closing the bag failed: {exc}')
            self.exit_code = 1
        counts = self.writer.message_counts
        self.get_logger().info(f'bag {self.output} closed: received {self.received}, '
                               f'written {counts}')


def main(args=None):
    return run_draining_node(BagRecorder, args)


if __name__ == '__main__':
    raise SystemExit(main())
