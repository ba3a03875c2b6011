"""
Compare the joint data of two bags, e.g. a replay against the original recording.

Compared are the ``sensor_msgs/msg/JointState`` and ``trajectory_msgs/msg/JointTrajectory``
(first point) topics of both bags.  Messages pair on their header stamp, as it is
(``align='stamp'``, a replay) or relative to each bag's first stamp (``'relative'``, two runs
of a case); ``'auto'`` takes the stamps as they are if the bags share any.  Values pair on
joint name.  Per topic, field and joint the largest and the RMS absolute difference are
reported, with the unpaired messages and the pairs whose joints or lengths differ.  NaN
equals NaN; NaN against a number is an infinite difference.
"""

from dataclasses import dataclass, field
import os
from typing import Iterable, Optional, Union

import numpy as np

from ..bag.reader import BagReader
from ..bag.typestore import BagError
from ..interface import stamp_to_ns

__all__ = ['BagComparison', 'FieldStats', 'TopicComparison', 'compare_bags', 'exceeds',
           'format_comparison']

JOINT_STATE = 'sensor_msgs/msg/JointState'
JOINT_TRAJECTORY = 'trajectory_msgs/msg/JointTrajectory'

#: Message type -> the fields compared.
FIELDS = {
    JOINT_STATE: ('position', 'velocity', 'effort'),
    JOINT_TRAJECTORY: ('positions', 'velocities', 'accelerations', 'effort'),
}

DEFAULT_TOLERANCE = 1e-9

#: Ways to pair messages; see the module docstring.
ALIGNMENTS = ('auto', 'stamp', 'relative')


@dataclass
class FieldStats:
    """Differences of one field of one joint over all matched message pairs."""

    count: int = 0
    max_abs: float = 0.0
    rms: float = 0.0


@dataclass
class TopicComparison:
    """Comparison of one topic; ``fields[field][joint]`` is a :class:`FieldStats`."""

    topic: str
    msgtype: str
    matched: int = 0
    unmatched_a: int = 0
    unmatched_b: int = 0
    layout_mismatches: int = 0
    fields: dict = field(default_factory=dict)

    @property
    def max_abs(self) -> float:
        """Largest absolute difference over all fields and joints (0.0 if none)."""
        return max((s.max_abs for joints in self.fields.values() for s in joints.values()),
                   default=0.0)


@dataclass
class BagComparison:
    """Result of :func:`compare_bags`."""

    path_a: str
    path_b: str
    tolerance: float
    alignment: str = 'stamp'
    topics: dict = field(default_factory=dict)
    only_in_a: list = field(default_factory=list)
    only_in_b: list = field(default_factory=list)
    missing: list = field(default_factory=list)
    type_mismatches: dict = field(default_factory=dict)

    @property
    def max_abs(self) -> float:
        """Largest absolute difference over all compared topics (0.0 if none)."""
        return max((t.max_abs for t in self.topics.values()), default=0.0)


def compare_bags(path_a: os.PathLike, path_b: os.PathLike,
                 topics: Union[str, Iterable[str], None] = None,
                 tolerance: float = DEFAULT_TOLERANCE, align: str = 'auto') -> BagComparison:
    """
    Compare the JointState / JointTrajectory topics of two bags.

    Named ``topics`` missing from a bag or not comparable are listed in ``missing``; without
    names every comparable topic of both bags is compared, and those of one bag only are
    listed in ``only_in_a`` / ``only_in_b``.  ``tolerance`` is kept for :func:`exceeds`.
    """
    if align not in ALIGNMENTS:
        raise BagError(f'invalid alignment {align!r}; expected one of {", ".join(ALIGNMENTS)}')
    with BagReader(path_a) as bag_a, BagReader(path_b) as bag_b:
        result = BagComparison(str(path_a), str(path_b), float(tolerance))
        types_a = {t.name: t.msgtype for t in bag_a.topics.values() if t.msgtype in FIELDS}
        types_b = {t.name: t.msgtype for t in bag_b.topics.values() if t.msgtype in FIELDS}
        if topics is None:
            names = sorted(types_a.keys() & types_b.keys())
            result.only_in_a = sorted(types_a.keys() - types_b.keys())
            result.only_in_b = sorted(types_b.keys() - types_a.keys())
        else:
            wanted = dict.fromkeys([topics] if isinstance(topics, str) else topics)
            names = [n for n in wanted if n in types_a and n in types_b]
            result.missing = [n for n in wanted if n not in names]
        result.type_mismatches = {n: (types_a[n], types_b[n]) for n in names
                                  if types_a[n] != types_b[n]}
        selected = [n for n in names if n not in result.type_mismatches]
        if not selected:
            return result
        samples_a, samples_b = _collect(bag_a, selected), _collect(bag_b, selected)
    result.alignment = _alignment(align, samples_a, samples_b)
    if result.alignment == 'relative':
        _make_relative(samples_a)
        _make_relative(samples_b)
    for name in selected:
        result.topics[name] = _compare_topic(name, types_a[name], samples_a[name],
                                             samples_b[name])
    return result


def exceeds(result: BagComparison, tolerance: Optional[float] = None,
            allow_unmatched: bool = False) -> bool:
    """
    Tell whether two bags differ by more than ``tolerance`` (default: the result's).

    Also true for unmatched messages (unless ``allow_unmatched``), layout mismatches,
    missing or differently typed topics, or nothing compared at all.
    """
    tol = result.tolerance if tolerance is None else float(tolerance)
    if result.missing or result.type_mismatches or not result.topics:
        return True
    return any(t.layout_mismatches or not t.max_abs <= tol
               or (not allow_unmatched and (t.unmatched_a or t.unmatched_b))
               for t in result.topics.values())


def format_comparison(result: BagComparison, tolerance: Optional[float] = None,
                      allow_unmatched: bool = False) -> str:
    """Return a text table of a :class:`BagComparison` and its verdict."""
    tol = result.tolerance if tolerance is None else float(tolerance)
    how = {'stamp': 'header stamps', 'relative': 'header stamps relative to the first one'}
    lines = [f'A: {result.path_a}', f'B: {result.path_b}', f'tolerance: {tol:g}',
             f'paired on: {how[result.alignment]}']
    rows = [('topic', 'field', 'joint', 'pairs', 'max_abs', 'rms', '')] + [
        (topic.topic, fname, joint, str(stats.count), f'{stats.max_abs:.3e}', f'{stats.rms:.3e}',
         '' if stats.max_abs <= tol else 'EXCEEDED')
        for topic in result.topics.values() for fname, joints in topic.fields.items()
        for joint, stats in joints.items()]
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines += ['  '.join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip() for row in rows]
    lines += [f'{t.topic} ({t.msgtype}): {t.matched} pairs, {t.unmatched_a} unmatched in A, '
              f'{t.unmatched_b} unmatched in B, {t.layout_mismatches} layout mismatches'
              for t in result.topics.values()]
    for label, names in (('only in A', result.only_in_a), ('only in B', result.only_in_b),
                         ('missing or not comparable in A or B', result.missing)):
        lines += [f'{label}: {", ".join(names)}'] if names else []
    lines += [f'{name}: type {type_a} in A but {type_b} in B'
              for name, (type_a, type_b) in result.type_mismatches.items()]
    lines += [] if result.topics else ['no topic compared']
    verdict = 'EXCEEDED' if exceeds(result, tol, allow_unmatched) else 'within tolerance'
    return '\n'.join(lines + [f'result: {verdict} (max_abs {result.max_abs:.3e})'])


def _alignment(align, samples_a, samples_b):
    """Return ``'stamp'`` or ``'relative'`` for the requested ``align``."""
    if align != 'auto':
        return align
    stamps_a = {s[0] for samples in samples_a.values() for s in samples}
    if any(s[0] in stamps_a for samples in samples_b.values() for s in samples):
        return 'stamp'
    return 'relative' if stamps_a else 'stamp'


def _make_relative(samples):
    """Subtract the earliest stamp (over all topics) from every stamp, in place."""
    origin = min((s[0] for items in samples.values() for s in items), default=0)
    for name, items in samples.items():
        samples[name] = [(stamp - origin, *rest) for stamp, *rest in items]


def _collect(bag, names):
    """Map each topic to a list of ``(stamp_ns, {field: {joint: value}}, no_point)``."""
    samples = {name: [] for name in names}
    for topic, msgtype, _, msg in bag.messages(names):
        stamp = stamp_to_ns(msg.header.stamp)
        if msgtype == JOINT_STATE:
            source, joint_names = msg, list(msg.name)
        else:
            source = msg.points[0] if len(msg.points) else None
            joint_names = list(msg.joint_names)
        values = {}
        for fname in FIELDS[msgtype] if source is not None else ():
            array = np.asarray(getattr(source, fname), dtype=float)
            if len(array):
                labels = [joint_names[i] if i < len(joint_names) else f'#{i}'
                          for i in range(len(array))]
                values[fname] = dict(zip(labels, array.tolist()))
        samples[topic].append((stamp, values, source is None))
    return samples


def _compare_topic(name, msgtype, samples_a, samples_b):
    """Pair the samples of one topic on their stamps and return its :class:`TopicComparison`."""
    result = TopicComparison(name, msgtype)
    by_stamp = {}
    for stamp, values, no_point in samples_b:
        by_stamp.setdefault(stamp, []).append((values, no_point))
    diffs = {}
    for stamp, values_a, no_point_a in samples_a:
        if not by_stamp.get(stamp):
            result.unmatched_a += 1
            continue
        values_b, no_point_b = by_stamp[stamp].pop(0)
        result.matched += 1
        mismatch = no_point_a != no_point_b or set(values_a) != set(values_b)
        for fname in FIELDS[msgtype]:
            joints_a, joints_b = values_a.get(fname, {}), values_b.get(fname, {})
            mismatch |= set(joints_a) != set(joints_b)
            for joint in [j for j in joints_a if j in joints_b]:
                diffs.setdefault(fname, {}).setdefault(joint, []).append(
                    (joints_a[joint], joints_b[joint]))
        result.layout_mismatches += int(mismatch)
    result.unmatched_b = sum(len(queue) for queue in by_stamp.values())
    for fname in FIELDS[msgtype]:
        for joint, pairs in diffs.get(fname, {}).items():
            a, b = np.asarray(pairs, dtype=float).T
            with np.errstate(over='ignore', invalid='ignore'):  # NaN = NaN; NaN vs x: inf
                diff = np.where((a == b) | (np.isnan(a) & np.isnan(b)), 0.0, np.abs(a - b))
                diff[np.isnan(diff)] = np.inf
                rms = float(np.sqrt(np.mean(np.square(diff))))
            result.fields.setdefault(fname, {})[joint] = FieldStats(
                len(diff), float(diff.max()), rms)
    return result
