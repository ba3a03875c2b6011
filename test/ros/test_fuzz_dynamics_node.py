"""
Fuzzing dynamics_node's JointState handling with malformed and extreme messages.

Every message is checked against a reference written here from the rules of the README
("Bad input"), independently of ``model/setpoint_stream.py``: names matched in any order
with extra joints ignored, a duplicate name, a missing joint, an empty or mismatched array
and a non-finite value of a configured joint are rejected, in that order of checks; a
repeated stamp is rejected; a backward stamp or a gap over ``max_gap`` starts a new stream
with acceleration 0; otherwise the acceleration is the backward difference of the velocity;
a non-finite torque is rejected.  No exception may escape, and the counts must add up.
"""

import copy
import math
import random

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState

from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import PARTS, torque_split_one
from twolink_dynamics.nodes.dynamics_node import DynamicsNode
from twolink_dynamics.ros.collector import Collector
from twolink_dynamics.ros.qos import STREAM_QOS

ROBOT = RobotParams()
JOINTS = ('joint1', 'joint2')
MAX_GAP_NS = 50_000_000  # max_gap:=0.05 for both the in-process and the process node
NS = 1_000_000_000
STAMP_MIN = -(2 ** 31) * NS            # builtin_interfaces/Time: int32 sec, uint32 nanosec
STAMP_SPAN = 2 ** 32 * NS
SPECIAL = [math.nan, math.inf, -math.inf, 1e300, -1e300, 1e155, -1e155, 1.7976931348623157e308,
           5e-324, -0.0, 0.0, 1e-300]
#: How many messages the in-process fuzz has fed so far (checked to reach MIN_MESSAGES).
FED = {'messages': 0, 'accepted': 0}
MIN_MESSAGES = 5000


# Reference model ------------------------------------------------------------------------------
class Reference:
    """The expected outcome of each message, from the README's rules."""

    def __init__(self, max_gap_ns=MAX_GAP_NS):
        self.max_gap_ns = max_gap_ns
        self.last = None  # (stamp_ns, qd) of the last accepted sample

    def expect(self, stamp_ns, names, position, velocity):
        """Return ('rejected', reason) or ('accepted', parts, new_stream)."""
        names = list(names)
        if len(set(names)) != len(names):
            return 'rejected', 'duplicate_name'
        if any(j not in names for j in JOINTS):
            return 'rejected', 'missing_joint'
        where = [names.index(j) for j in JOINTS]
        picked = []
        for field, values in (('position', position), ('velocity', velocity)):
            if not len(values):
                return 'rejected', f'missing_{field}'
            if len(values) != len(names):
                return 'rejected', 'length_mismatch'
            chosen = [float(values[i]) for i in where]
            if any(math.isnan(v) or math.isinf(v) for v in chosen):
                return 'rejected', 'non_finite'
            picked.append(chosen)
        q, qd = picked
        if self.last is not None and stamp_ns == self.last[0]:
            return 'rejected', 'repeated_stamp'
        new_stream = (self.last is None or stamp_ns < self.last[0]
                      or stamp_ns - self.last[0] > self.max_gap_ns)
        if new_stream:
            qdd = [0.0, 0.0]
        else:
            dt = (stamp_ns - self.last[0]) / NS
            qdd = [(v - v0) / dt for v, v0 in zip(qd, self.last[1])]
        parts = torque_split_one(ROBOT, q, qd, qdd)
        if not all(math.isfinite(v) for v in parts[-1]):
            return 'rejected', 'non_finite_result'
        self.last = (stamp_ns, qd)
        return 'accepted', parts, new_stream


def close(a, b):
    return all(math.isclose(x, y, rel_tol=1e-9, abs_tol=1e-9) for x, y in zip(a, b))


def to_time(stamp_ns, denormalize=False):
    """Return a Time for ``stamp_ns``, optionally with nanosec >= 1e9 (same instant)."""
    sec, nanosec = divmod(stamp_ns, NS)
    if denormalize and sec > -(2 ** 31):
        sec, nanosec = sec - 1, nanosec + NS
    return Time(sec=sec, nanosec=nanosec)


def wrap_stamp(stamp_ns):
    return (stamp_ns - STAMP_MIN) % STAMP_SPAN + STAMP_MIN


def joint_state(stamp, names, position, velocity, effort=()):
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = 'fuzz'
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def message_stamp_ns(msg):
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


# Hypothesis strategies --------------------------------------------------------------------------
MODERATE = st.floats(-5.0, 5.0, allow_nan=False)
ANY_VALUE = st.one_of(MODERATE, MODERATE, st.sampled_from(SPECIAL),
                      st.floats(allow_nan=True, allow_infinity=True))
NAMES = st.one_of(
    st.permutations(JOINTS), st.permutations(JOINTS),                   # in any order
    st.permutations(JOINTS + ('gripper',)),                               # an extra joint
    st.permutations(JOINTS + ('gripper', 'wrist', 'base')),               # several extras
    st.lists(st.sampled_from(JOINTS + ('gripper', '', 'Joint1', 'joint1 ', 'ünïcode')),
             max_size=6),                                                # unknown, duplicates
)
STEP = st.one_of(
    st.integers(1_000_000, 20_000_000), st.integers(1_000_000, 20_000_000),   # 1-20 ms
    st.just(0),                                                           # repeated
    st.integers(-10 * NS, -1),                                             # backwards
    st.just(MAX_GAP_NS), st.just(MAX_GAP_NS + 1), st.just(1),              # at the limits
    st.integers(MAX_GAP_NS + 1, 10 ** 6 * NS),                             # far apart
    st.just('absolute'),                                                  # anywhere
)


@st.composite
def fuzz_message(draw):
    """Return (step_ns or None for an absolute stamp, absolute, denormalize, names, pos, vel)."""
    names = list(draw(NAMES))
    clean = draw(st.sampled_from([True, True, False]))
    arrays = []
    for _ in range(2):
        mode = draw(st.sampled_from(['match'] * 8 + ['empty', 'short', 'long']))
        length = {'match': len(names), 'empty': 0, 'short': max(len(names) - 1, 0),
                  'long': len(names) + 1}[mode]
        arrays.append(draw(st.lists(MODERATE if clean else ANY_VALUE, min_size=length,
                                    max_size=length)))
    step = draw(STEP)
    stamp = None
    if step == 'absolute':
        step, stamp = 0, draw(st.integers(STAMP_MIN, STAMP_MIN + STAMP_SPAN - 1))
    effort = draw(st.sampled_from([(), (), (), (math.nan, 1e300)]))
    return step, stamp, draw(st.booleans()), names, arrays[0], arrays[1], effort


def make_messages(specs, start_ns=1_000 * NS):
    stamp_ns = start_ns
    messages = []
    for step, absolute, denormalize, names, position, velocity, effort in specs:
        stamp_ns = wrap_stamp(absolute if absolute is not None else stamp_ns + step)
        messages.append(joint_state(to_time(stamp_ns, denormalize), names, position, velocity,
                                    effort))
    return messages


# In-process node --------------------------------------------------------------------------------
def dynamics_node_on(context):
    """Create the package's DynamicsNode on ``context`` (its __init__ takes no arguments)."""
    class OnContext(Node):

        def __init__(self, node_name, **kwargs):
            super().__init__(node_name, context=context, **kwargs)

    class FuzzedDynamicsNode(DynamicsNode, OnContext):
        """DynamicsNode whose Node base is created on ``context``."""

    return FuzzedDynamicsNode()


@pytest.fixture(scope='module')
def fuzz_context():
    from conftest import _DOMAINS
    context = rclpy.Context()
    rclpy.init(args=['--ros-args', '-p', f'max_gap:={MAX_GAP_NS / NS}',
                     '-p', 'error_log_period:=3600.0', '--log-level', 'fatal'],
               context=context, domain_id=1 + next(_DOMAINS) % 230)
    yield context
    rclpy.shutdown(context=context)
    print(f'in-process fuzz: {FED}')
    assert FED['messages'] >= MIN_MESSAGES, FED
    assert FED['accepted'] >= MIN_MESSAGES // 5, FED


def deliver(node, msg):
    """Call the node's callback as the executor does: with the next sequence number."""
    node.test_sequence = getattr(node, 'test_sequence', 0) + 1
    node.on_joint_state(msg, {'publication_sequence_number': node.test_sequence})


def record_publishes(node):
    """
    Replace every feedforward publisher's ``publish`` with a list recorder.

    A copy is kept, as publish() serializes the message at once and the node may reuse it.
    """
    published = {part: [] for part in PARTS}
    for part, publisher in node.publishers_by_part.items():
        publisher.publish = (lambda store: lambda msg: store.append(copy.deepcopy(msg)))(
            published[part])
    return published


def feed_and_check(node, messages):
    published = record_publishes(node)
    reference = Reference()
    expected_rejected = dict.fromkeys(node.rejected, 0)
    accepted = 0
    for i, msg in enumerate(messages):
        before = len(published['total'])
        expected = reference.expect(message_stamp_ns(msg), msg.name, msg.position,
                                    msg.velocity)
        deliver(node, msg)  # any exception escaping fails the test
        outputs = [published[part][before:] for part in PARTS]
        if expected[0] == 'rejected':
            expected_rejected[expected[1]] += 1
            assert all(not out for out in outputs), (i, msg, expected)
            assert node.rejected == expected_rejected, (i, msg, expected, node.rejected)
            continue
        accepted += 1
        assert all(len(out) == 1 for out in outputs), (i, msg, expected, node.rejected)
        assert node.accepted == accepted, (i, msg, expected)
        for part, out, values in zip(PARTS, outputs, expected[1]):
            assert list(out[0].name) == list(JOINTS)
            assert out[0].header.stamp == msg.header.stamp
            assert close(out[0].effort, values), (i, part, msg, list(out[0].effort), values)
    assert node.accepted + sum(node.rejected.values()) == len(messages)
    assert node.rejected == expected_rejected
    return accepted


@settings(max_examples=160, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(st.lists(fuzz_message(), min_size=30, max_size=60))
def test_fuzz_in_process(fuzz_context, specs):
    node = dynamics_node_on(fuzz_context)
    try:
        messages = make_messages(specs)
        FED['accepted'] += feed_and_check(node, messages)
        FED['messages'] += len(messages)
    finally:
        node.destroy_node()


def test_streams_and_limits_in_process(fuzz_context):
    """Spell out the stream rules once on a hand-made sequence (the fuzz relies on them)."""
    node = dynamics_node_on(fuzz_context)
    try:
        published = record_publishes(node)
        t0 = 5 * NS
        q = (0.3, -0.4)
        sequence = [
            (t0, (0.1, 0.2)),                          # first sample: new stream
            (t0 + 10_000_000, (0.2, 0.1)),             # backward difference
            (t0 + 10_000_000, (0.5, 0.5)),             # repeated stamp: rejected
            (t0 + 10_000_000 + MAX_GAP_NS, (0.3, 0.3)),  # gap == max_gap: same stream
            (t0 + 20_000_000 + 2 * MAX_GAP_NS, (0.4, 0.4)),  # gap > max_gap: new stream
            (t0, (0.1, 0.1)),                          # backwards: new stream
        ]
        for stamp_ns, qd in sequence:
            deliver(node, joint_state(to_time(stamp_ns), JOINTS, q, qd))
        acc = [list(m.effort) for m in published['acc']]
        assert len(acc) == 5 and node.rejected['repeated_stamp'] == 1
        assert acc[0] == [0.0, 0.0] and acc[3] == [0.0, 0.0] and acc[4] == [0.0, 0.0]
        assert close(published['total'][1].effort,
                     torque_split_one(ROBOT, q, (0.2, 0.1), (10.0, -10.0))[-1])
        assert close(published['total'][2].effort,
                     torque_split_one(ROBOT, q, (0.3, 0.3), (2.0, 4.0))[-1])
        assert node.streams_started == 3
    finally:
        node.destroy_node()


# Over the wire ----------------------------------------------------------------------------------
def random_messages(rng, count, start_ns=2_000 * NS):
    """Mixed good and bad JointStates from a seeded generator (the same kinds as above)."""
    stamp_ns = start_ns
    messages = []
    for _ in range(count):
        kind = rng.choice(['good'] * 6 + ['names', 'values', 'lengths', 'stamp', 'huge'])
        names = list(JOINTS) + rng.choice([[], [], ['gripper']])
        rng.shuffle(names)
        position = [rng.uniform(-3, 3) for _ in names]
        velocity = [rng.uniform(-2, 2) for _ in names]
        step = rng.randint(1_000_000, 10_000_000)
        if kind == 'names':
            names = rng.choice([['joint1', 'joint1'], ['joint1', 'elbow'], [],
                                ['joint2', 'joint1', 'joint2']])
            position, velocity = position[:len(names)], velocity[:len(names)]
            position += [0.0] * (len(names) - len(position))
            velocity += [0.0] * (len(names) - len(velocity))
        elif kind == 'values':
            rng.choice([position, velocity])[rng.randrange(len(names))] = rng.choice(SPECIAL)
        elif kind == 'lengths':
            field = rng.choice([position, velocity])
            del field[rng.randrange(len(field)):]
        elif kind == 'stamp':
            step = rng.choice([0, 0, -rng.randint(1, 10 * NS), MAX_GAP_NS + 1,
                               rng.randint(MAX_GAP_NS, 100 * NS)])
        elif kind == 'huge':
            velocity[rng.randrange(len(names))] = rng.choice([1e155, -1e300, 1e300])
        stamp_ns += step
        messages.append(joint_state(to_time(stamp_ns, rng.random() < 0.1), names, position,
                                    velocity))
    return messages


@pytest.mark.ros
def test_fuzz_over_the_wire(ros_graph):
    process = ros_graph.start('dynamics_node', '-p', 'diagnostics_period:=0.2',
                              '-p', f'max_gap:={MAX_GAP_NS / NS}', '-p', 'wait_for_subscribers:=1')
    source = ros_graph.add(Node, 'fuzz_source')
    publisher = source.create_publisher(JointState, 'joint_setpoints', STREAM_QOS)
    collector = ros_graph.add(Collector, {'feedforward_effort': JointState,
                                          '/diagnostics': DiagnosticArray})
    assert ros_graph.spin_until(
        lambda: collector.publishers_matched(['feedforward_effort', '/diagnostics'])
        and publisher.get_subscription_count() >= 1, 30.0), process.output()
    messages = random_messages(random.Random(20260607), 2000)
    reference = Reference()
    expected = [reference.expect(message_stamp_ns(m), m.name, m.position, m.velocity)
                for m in messages]
    accepted = [e for e in expected if e[0] == 'accepted']
    rejected = {}
    for e in expected:
        if e[0] == 'rejected':
            rejected[e[1]] = rejected.get(e[1], 0) + 1
    assert len(accepted) > 500 and len(rejected) >= 6, rejected
    for first in range(0, len(messages), 200):
        for msg in messages[first:first + 200]:
            publisher.publish(msg)
        ros_graph.spin_for(0.05)

    def diagnostics():
        if not collector.messages['/diagnostics']:
            return {}
        return {kv.key: kv.value for kv in collector.messages['/diagnostics'][-1].status[0].values}

    assert ros_graph.spin_until(
        lambda: int(diagnostics().get('accepted', 0)) + int(diagnostics().get('rejected', 0))
        == len(messages), 30.0), diagnostics()
    assert ros_graph.spin_until(
        lambda: collector.count('feedforward_effort') >= len(accepted), 10.0)
    ros_graph.spin_for(0.3)
    values = diagnostics()
    assert int(values['accepted']) == len(accepted)
    assert {k[len('rejected.'):]: int(v) for k, v in values.items()
            if k.startswith('rejected.') and int(v)} == rejected
    assert collector.count('feedforward_effort') == len(accepted)
    for msg, (_, parts, _) in zip(collector.messages['feedforward_effort'], accepted):
        assert close(msg.effort, parts[-1]), (list(msg.effort), parts[-1])
    assert process.poll() is None, process.output()
    assert 'Traceback' not in process.output()
