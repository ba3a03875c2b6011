"""
bag_recorder: records topics to a rosbag2 bag (MCAP), as ``ros2 bag record`` does.

Every message is kept as the serialized bytes received (no decode), stamped with the
node's clock at reception. The run's parameters (robot, case) go into the bag's metadata,
and so does the robot they name (``twolink_dynamics.robot``: the URDF's sha256, path and
name, or the paper arm's parameters; see plots/robot_identity.py), so ``bag_tools compare``
can tell bags of different robots apart.

Partial bags (docs/reliability.md): the bag's ``custom_data`` says
``twolink_dynamics.complete: "false"`` from the moment it is opened (so a recorder that is
killed leaves a bag that says so), and :meth:`BagRecorder.close` writes the verdict.  With
``expected_samples`` > 0 (``run_case`` passes N + 1) the bag is complete only when every
recorded topic except ``/diagnostics`` holds exactly that many messages; fewer means the
recording was cut short, more that a second publisher was on the graph.  Without it the
recorder cannot tell and writes ``"unknown"``.

One recorder, many bags (docs/main_job.md): ``output``, ``overwrite``, ``expected_samples``
and the run parameters (every parameter that is not the recorder's own) can be set while it
runs; they describe the *next* bag.  The ``~/split_bag`` service (std_srvs/srv/Trigger) then
takes what has already arrived, closes the current bag with its verdict and goes on recording
into a new bag at ``output``, as ``ros2 bag record``'s ``~/split_bagfile`` goes on into a new
file.
"""

import array
import json
import os
import time

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from ..bag.completeness import NOT_CLOSED, verdict_marks
from ..bag.typestore import BagError
from ..bag.writer import BagWriter
from ..node_parameters import RCLPY_PARAMETERS
from ..parameter_schema import node_schema
from ..plots.robot_identity import ROBOT_KEY, robot_record
from ..ros import queued
from ..ros.message_types import message_class, qos_to_yaml
from ..ros.node_main import DRAIN_LIMIT, DRAIN_QUIET_PERIOD, run_draining_node
from ..ros.params import declare_parameters, ParameterError
from ..ros.qos import STREAM_DEPTH

#: What the recorder records unless told otherwise (parameters/bag_recorder.yaml).
DEFAULT_TOPICS = list(node_schema('bag_recorder')['topics'].default)
OWN_PARAMETERS = set(node_schema('bag_recorder')) | set(RCLPY_PARAMETERS)
#: Topics that ``expected_samples`` does not apply to (their count depends on timing).
UNCOUNTED_TOPICS = {'/diagnostics'}


class BagRecorder(Node):
    """Subscribes (raw) to ``topics`` once they appear in the graph and writes a bag."""

    NODE_NAME = 'bag_recorder'

    def __init__(self):
        # No automatically_declare_parameters_from_overrides: rclpy's Node() raises a
        # ValueError naming no parameter for an empty list (topics:=[]), before any check of
        # ours could run. The other parameters (robot, case) are declared below as given.
        super().__init__(self.NODE_NAME, allow_undeclared_parameters=True)
        parameters = declare_parameters(
            self, writable=('output', 'overwrite', 'expected_samples'))
        self.topic_names = [self.resolve_topic_name(t) for t in parameters.topics]
        output, storage, overwrite, flush_period = (
            parameters.output, parameters.storage, parameters.overwrite, parameters.flush_period)
        self.expected_samples = parameters.expected_samples
        self.executor_kind = parameters.executor
        self.passed_through = self._declare_passed_through()
        self.storage = storage
        self.flush_period = flush_period
        try:
            self.writer = self.open_bag(output, overwrite)
        except BagError as exc:
            raise ParameterError(str(exc)) from None
        self.output = output
        #: Messages received per topic for the current bag.
        self.received = {}
        #: Topic -> (type name, offered QoS yaml) of every topic subscribed (or refused: None).
        self.topic_types = {}
        self.subscriptions_by_topic = {}
        self.failed = None
        self.done = None
        self.exit_code = 0
        self.flush_timer = self.create_timer(flush_period, self.flush)
        self.discovery_timer = self.create_timer(parameters.discovery_period, self.discover)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.split_service = self.create_service(Trigger, '~/split_bag', self.on_split_bag)
        self.get_logger().info(f'recording {self.topic_names} to {output} ({storage})')
        self.discover()

    def open_bag(self, output, overwrite):
        """Open a bag at ``output``, marked incomplete, with the run parameters as they are."""
        marks = verdict_marks('false', NOT_CLOSED)  # until close() gives the verdict
        return BagWriter(output, overwrite=overwrite,
                         custom_data={**self.run_parameters(), **marks},
                         flush_interval=self.flush_period)

    def _declare_passed_through(self):
        """Declare, as given, every override that is not the recorder's own; return them."""
        values = {}
        # rclpy has no public accessor for a node's overrides (the params files and -p).
        for name, parameter in sorted(self._parameter_overrides.items()):
            if name in OWN_PARAMETERS or name.startswith('qos_overrides'):
                continue
            value = parameter.value
            if value is None:  # an empty list: rcl gives it no type
                values[name] = []
                continue
            if not self.has_parameter(name):
                # Dynamically typed: the next bag's run may give it another type, or none.
                self.declare_parameter(name, value, ParameterDescriptor(dynamic_typing=True))
            values[name] = self.get_parameter(name).value
        return values

    def on_set_parameters(self, parameters):
        """Check a new ``output`` at once; keep the run parameters for the next bag."""
        changes = {p.name: p for p in parameters}
        output = changes['output'].value if 'output' in changes else None
        if output is not None:
            overwrite = (changes['overwrite'].value if 'overwrite' in changes
                         else self.get_parameter('overwrite').value)
            problem = self.next_output_problem(output, overwrite)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        for name, parameter in changes.items():
            if name in OWN_PARAMETERS or name.startswith('qos_overrides'):
                continue
            if parameter.type_ == Parameter.Type.NOT_SET:
                self.passed_through.pop(name, None)   # deleted: not in the next bag
            else:
                value = parameter.value
                self.passed_through[name] = (
                    list(value) if isinstance(value, (list, tuple, array.array)) else value)
        return SetParametersResult(successful=True)

    def next_output_problem(self, output, overwrite):
        """Return why ``output`` cannot be the next bag, or '' if it can."""
        if not output:
            return "parameter 'output' (the next bag directory) must not be empty"
        if os.path.abspath(output) == os.path.abspath(self.output):
            return f'{output} is the bag being recorded; give the next bag another directory'
        if os.path.lexists(output) and not overwrite and not (
                os.path.isdir(output) and not os.listdir(output)):
            return (f'{output} already exists; choose another directory or set overwrite '
                    'to replace it')
        return ''

    def run_parameters(self):
        """
        Every parameter the recorder was given that is not its own: robot, case, rate.

        Also the robot they name, the URDF file hashed now (when the bag is opened).
        """
        values = {name: list(value) if isinstance(value, (list, tuple)) else value
                  for name, value in self.passed_through.items()}
        return {'twolink_dynamics.parameters': json.dumps(values, sort_keys=True),
                ROBOT_KEY: json.dumps(robot_record(values), sort_keys=True),
                'twolink_dynamics.recorder': 'twolink_dynamics bag_recorder'}

    def completeness(self):
        """Return ``(complete, reason)``: 'true', 'false' or 'unknown', and why."""
        if self.failed is not None:
            return 'false', f'recording failed: {self.failed}'
        counts = self.writer.message_counts
        if not self.expected_samples:
            return 'unknown', ('bag_recorder was not told how many samples to expect '
                               '(expected_samples); it recorded until it was stopped')
        expected = self.expected_samples
        counted = [t for t in self.topic_names if t not in UNCOUNTED_TOPICS]
        short = {t: counts.get(t, 0) for t in counted if counts.get(t, 0) < expected}
        extra = {t: counts.get(t, 0) for t in counted if counts.get(t, 0) > expected}
        if not short and not extra:
            return 'true', ''
        parts = []
        if short:
            parts.append('recording interrupted before the run ended: '
                         + _counts_text(short, expected, len(counted)))
        if extra:
            parts.append('more messages than the run publishes (a second publisher on the '
                         'graph?): ' + _counts_text(extra, expected, len(counted)))
        return 'false', '; '.join(parts)

    def discover(self):
        """Subscribe to every wanted topic that now has a publisher."""
        types = dict(self.get_topic_names_and_types())
        for topic in self.topic_names:
            if topic in self.topic_types or topic not in types:
                continue
            type_name = types[topic][0]
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            offered = qos_to_yaml([p.qos_profile for p in publishers])
            try:
                msg_class = message_class(type_name)
                self.writer.add_topic(topic, type_name, offered)
            except (ValueError, BagError) as exc:
                self.get_logger().error(f'cannot record {topic}: {exc}')
                self.topic_types[topic] = None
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
            self.topic_types[topic] = (type_name, offered)
            self.received.setdefault(topic, 0)
            self.subscriptions_by_topic[topic] = self.create_subscription(
                msg_class, topic, self._writer_for(topic), qos, raw=True)
            self.get_logger().info(f'subscribed to {topic} [{type_name}]')
        if all(t in self.topic_types for t in self.topic_names):
            self.discovery_timer.cancel()

    def _writer_for(self, topic):
        clock = self.get_clock()

        def write(raw):
            self.received[topic] = self.received.get(topic, 0) + 1
            if self.failed is not None:
                return
            try:
                self.writer.write(topic, clock.now().nanoseconds, raw)
            except BagError as exc:
                self.fail(exc)
        return write

    def take_queued(self):
        """Write every message already queued in the subscriptions; return how many."""
        taken = 0
        for topic, subscription in self.subscriptions_by_topic.items():
            write = self._writer_for(topic)
            while True:
                message = queued.take_queued(subscription)
                if message is None:
                    break
                write(message[0])
                taken += 1
        return taken

    def expected_reached(self):
        """Tell whether every counted topic has received ``expected_samples`` (if set)."""
        counted = [t for t in self.topic_names if t not in UNCOUNTED_TOPICS]
        return bool(self.expected_samples) and all(
            self.received.get(t, 0) >= self.expected_samples for t in counted)

    def drain(self):
        """
        Take what has arrived: until every expected sample is in, or nothing comes.

        With ``expected_samples`` it waits for them (at most DRAIN_LIMIT) even through
        a quiet spell: a reliable writer resends what a late-matched reader missed only at
        its next heartbeat (Fast DDS: every 3 s).
        """
        quiet_since = time.monotonic()
        deadline = quiet_since + DRAIN_LIMIT
        while True:
            if self.take_queued():
                quiet_since = time.monotonic()
            now = time.monotonic()
            if self.expected_reached() or now >= deadline or (
                    not self.expected_samples and now - quiet_since >= DRAIN_QUIET_PERIOD):
                return
            time.sleep(0.005)

    def drained(self):
        """Tell whether nothing more is awaited: no expected_samples, or all of them in."""
        return not self.expected_samples or self.expected_reached()

    def on_split_bag(self, _request, response):
        """Close the current bag (with its verdict) and go on recording into ``output``."""
        output = self.get_parameter('output').value
        overwrite = self.get_parameter('overwrite').value
        problem = self.next_output_problem(output, overwrite)
        if not problem and self.failed is not None:
            problem = f'recording has failed ({self.failed}); no new bag is started'
        if problem:
            response.success, response.message = False, f'not split: {problem}'
            return response
        self.drain()
        try:
            writer = self.open_bag(output, overwrite)
            for topic, known in self.topic_types.items():
                if known is not None:
                    writer.add_topic(topic, *known)
        except BagError as exc:
            response.success = False
            response.message = f'not split: {exc}; still recording to {self.output}'
            return response
        closed = self.output
        complete, reason = self.close()
        self.writer, self.output = writer, output
        self.expected_samples = self.get_parameter('expected_samples').value
        self.received = dict.fromkeys(self.received, 0)
        response.success = True
        response.message = (f'closed {closed} (complete: {complete}'
                            + (f': {reason}' if reason else '') + f'); recording to {output}')
        self.get_logger().info(f'recording to {output}')
        return response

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
        """
        Mark the bag complete or partial, close it (also on SIGINT/SIGTERM), log counts.

        Returns ``(complete, reason)``, the verdict written.
        """
        complete, reason = self.completeness()
        try:
            if self.failed is None:
                for key, value in verdict_marks(complete, reason).items():
                    self.writer.set_custom_data(key, value)
            self.writer.close()
        except BagError as exc:
            self.get_logger().error(f'closing the bag failed: {exc}')
            self.exit_code = 1
        counts = self.writer.message_counts
        self.get_logger().info(f'bag {self.output} closed: received {self.received}, '
                               f'written {counts}; complete: {complete}'
                               + (f' ({reason})' if reason else ''))
        return complete, reason


def _counts_text(counts, expected, topics):
    """Return '12 of 601 samples on every recorded topic' or '/a 12 of 601, /b 3 of 601'."""
    values = set(counts.values())
    if len(counts) == topics and len(values) == 1:
        return f'{values.pop()} of {expected} samples on every recorded topic'
    return ', '.join(f'{topic} {n} of {expected}' for topic, n in counts.items())


def main(args=None):
    return run_draining_node(BagRecorder, args)


if __name__ == '__main__':
    raise SystemExit(main())
