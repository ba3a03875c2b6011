"""The interface module: joint order, stamps, and topic names that the reference bags carry."""

import os

import pytest

from twolink_dynamics.bag.reader import BagReader
from twolink_dynamics.interface import (
    DIAGNOSTICS_TOPIC, joint_columns, JointOrderError, ns_to_sec_nanosec, PART_TOPICS,
    SETPOINT_TOPIC, SETPOINT_TRAJECTORY_TOPIC, stamp_to_ns)
from twolink_dynamics.ros.stamps import ns_to_time

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
BAGS = os.path.join(REPO_ROOT, 'bags')


def test_joint_columns_reorder_and_ignore_extra_names():
    assert joint_columns(['b', 'x', 'a'], ['a', 'b']) == [2, 0]


@pytest.mark.parametrize('names, reason', [
    (['a', 'a', 'b'], 'duplicate_name'), (['a', 'c'], 'missing_joint'), ([], 'missing_joint')])
def test_joint_columns_refuse_with_a_reason(names, reason):
    with pytest.raises(JointOrderError) as caught:
        joint_columns(names, ['a', 'b'])
    assert caught.value.reason == reason


@pytest.mark.parametrize('ns', [0, 1, 999_999_999, 1_000_000_000, 1_797_435_959_558_408_034])
def test_stamps_round_trip_exactly(ns):
    sec, nanosec = ns_to_sec_nanosec(ns)
    assert 0 <= nanosec < 1_000_000_000
    assert stamp_to_ns(ns_to_time(ns)) == ns


def test_reference_bags_carry_exactly_the_interface_topics():
    expected = {'/' + SETPOINT_TOPIC, '/' + SETPOINT_TRAJECTORY_TOPIC, DIAGNOSTICS_TOPIC,
                *('/' + topic for topic in PART_TOPICS.values())}
    with BagReader(os.path.join(BAGS, 'fig22')) as reader:
        assert set(reader.topics) == expected
