"""
Compare the joint data of two bags, e.g. a replay against the original recording.

Topics compared: those of type ``sensor_msgs/msg/JointState`` (fields ``position``,
``velocity``, ``effort``) and ``trajectory_msgs/msg/JointTrajectory`` (the first point's
``positions``, ``velocities``, ``accelerations``, ``effort``) present in both bags.
Messages are paired on their header stamp (exact match; several messages with one stamp are
paired in order), values on joint name.  The stamps are compared either as they are
(``align='stamp'``: a replay of a bag) or relative to the earliest stamp of the compared
topics in each bag (``align='relative'``: two runs of one case started at different times,
stamped ``start + t_k``); ``align='auto'`` (the default) takes the stamps as they are if the
bags have any stamp in common, else relative ones.  Per topic, field and joint the largest
absolute difference and the RMS difference over the pairs are reported; stamps found in only
one bag are counted as unmatched, and pairs whose joints or array lengths differ as layout
mismatches.  NaN equals NaN; NaN against a number is an infinite difference.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from .reader import BagReader
from .typestore import BagError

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
    def max_abs(self):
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
    def max_abs(self):
        """Largest absolute difference over all compared topics (0.0 if none)."""
        return max((t.max_abs for t in self.topics.values()), default=0.0)


def compare_bags(path_a, path_b, topics=None, tolerance=DEFAULT_TOLERANCE, align='auto'):
    """
    Compare the JointState / JointTrajectory topics of two bags.

    ``topics`` (names) restricts the comparison; a named topic missing from either bag, or
    of a type that cannot be compared, is listed in ``missing``.  Without ``topics`` every
    comparable topic present in both bags is compared, and comparable topics present in only
    one are listed in ``only_in_a`` / ``only_in_b``.  ``tolerance`` is stored in the result
    for :func:`exceeds` and :func:`format_comparison`.  ``align`` is ``'auto'``,
    ``'stamp'`` or ``'relative'`` (see the module docstring); the result's ``alignment``
    says which was used.  Returns a :class:`BagComparison`.
    """
    if align not in ALIGNMENTS:
        raise BagError(f'invalid alignment {align!r}; expected one of {", ".join(ALIGNMENTS)}')
    if isinstance(topics, str):
        topics = [topics]
    with BagReader(path_a) as bag_a, BagReader(path_b) as bag_b:
        result = BagComparison(str(path_a), str(path_b), float(tolerance))
        types_a = {t.name: t.msgtype for t in bag_a.topics.values()}
        types_b = {t.name: t.msgtype for t in bag_b.topics.values()}
        if topics is None:
            comparable_a = {n for n, t in types_a.items() if t in FIELDS}
            comparable_b = {n for n, t in types_b.items() if t in FIELDS}
            names = sorted(comparable_a & comparable_b)
            result.only_in_a = sorted(comparable_a - comparable_b)
            result.only_in_b = sorted(comparable_b - comparable_a)
        else:
            names = []
            for name in dict.fromkeys(topics):
                if types_a.get(name) in FIELDS and types_b.get(name) in FIELDS:
                    names.append(name)
                else:
                    result.missing.append(name)
        selected = []
        for name in names:
            if types_a[name] != types_b[name]:
                result.type_mismatches[name] = (types_a[name], types_b[name])
            else:
                selected.append(name)
        if not selected:
            return result
        samples_a = _collect(bag_a, selected)
        samples_b = _collect(bag_b, selected)
    result.alignment = _alignment(align, samples_a, samples_b)
    if result.alignment == 'relative':
        _make_relative(samples_a)
        _make_relative(samples_b)
    for name in selected:
        result.topics[name] = _compare_topic(name, types_a[name], samples_a[name],
                                             samples_b[name])
    return result


def exceeds(result, tolerance=None, allow_unmatched=False):
    """
    Tell whether two bags differ by more than ``tolerance`` (default: the result's).

    Also true for structural differences: unmatched messages (unless ``allow_unmatched``),
    layout mismatches, missing or differently typed topics, or nothing compared at all.
    """
    tol = result.tolerance if tolerance is None else float(tolerance)
    if result.missing or result.type_mismatches or not result.topics:
        return True
    for topic in result.topics.values():
        if topic.layout_mismatches or not (topic.max_abs <= tol):
            return True
        if not allow_unmatched and (topic.unmatched_a or topic.unmatched_b):
            return True
    return False


def format_comparison(result, tolerance=None, allow_unmatched=False):
    """Return a text table of a :class:`BagComparison` and its verdict."""
    tol = result.tolerance if tolerance is None else float(tolerance)
    how = {'stamp': 'header stamps', 'relative': 'header stamps relative to the first one'}
    lines = [f'A: {result.path_a}', f'B: {result.path_b}', f'tolerance: {tol:g}',
             f'paired on: {how[result.alignment]}']
    rows = [('topic', 'field', 'joint', 'pairs', 'max_abs', 'rms', '')]
    for topic in result.topics.values():
        for fname, joints in topic.fields.items():
            for joint, stats in joints.items():
                flag = '' if stats.max_abs <= tol else 'EXCEEDED'
                rows.append((topic.topic, fname, joint, str(stats.count),
                             f'{stats.max_abs:.3e}', f'{stats.rms:.3e}', flag))
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    for row in rows:
        lines.append('  '.join(cell.ljust(w) for cell, w in zip(row, widths)).rstrip())
    for topic in result.topics.values():
        lines.append(f'{topic.topic} ({topic.msgtype}): {topic.matched} pairs, '
                     f'{topic.unmatched_a} unmatched in A, {topic.unmatched_b} unmatched in '
                     f'B, {topic.layout_mismatches} layout mismatches')
    if result.only_in_a:
        lines.append(f'only in A: {", ".join(result.only_in_a)}')
    if result.only_in_b:
        lines.append(f'only in B: {", ".join(result.only_in_b)}')
    if result.missing:
        lines.append(f'missing or not comparable in A or B: {", ".join(result.missing)}')
    for name, (type_a, type_b) in result.type_mismatches.items():
        lines.append(f'{name}: type {type_a} in A but {type_b} in B')
    if not result.topics:
        lines.append('no topic compared')
    verdict = 'EXCEEDED' if exceeds(result, tol, allow_unmatched) else 'within tolerance'
    lines.append(f'result: {verdict} (max_abs {result.max_abs:.3e})')
    return '\n'.join(lines)


def _alignment(align, samples_a, samples_b):
    """Return ``'stamp'`` or ``'relative'`` for the requested ``align``."""
    if align != 'auto':
        return align
    stamps_a = {s[0] for samples in samples_a.values() for s in samples}
    for samples in samples_b.values():
        if any(s[0] in stamps_a for s in samples):
            return 'stamp'
    return 'relative' if stamps_a else 'stamp'


def _make_relative(samples):
    """Subtract the earliest stamp (over all topics) from every stamp, in place."""
    origin = min((s[0] for items in samples.values() for s in items), default=0)
    for name, items in samples.items():
        samples[name] = [(stamp - origin, *rest) for stamp, *rest in items]


def _collect(bag, names):
    """Map each topic to a list of ``(stamp_ns, {field: {joint: value}})`` in bag order."""
    samples = {name: [] for name in names}
    for topic, msgtype, _, msg in bag.messages(names):
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if msgtype == JOINT_STATE:
            source, joint_names = msg, list(msg.name)
        else:
            source = msg.points[0] if len(msg.points) else None
            joint_names = list(msg.joint_names)
        values = {}
        for fname in FIELDS[msgtype]:
            array = np.asarray(getattr(source, fname), dtype=float) if source is not None \
                else np.zeros(0)
            if len(array):
                values[fname] = dict(zip(_labels(joint_names, len(array)), array.tolist()))
        samples[topic].append((stamp, values, source is None))
    return samples


def _labels(joint_names, count):
    """Return joint labels for ``count`` values: the names, or ``#i`` where names are missing."""
    if len(joint_names) == count:
        return joint_names
    return [joint_names[i] if i < len(joint_names) else f'#{i}' for i in range(count)]


def _difference(a, b):
    if a == b or (math.isnan(a) and math.isnan(b)):
        return 0.0
    diff = abs(a - b)
    return math.inf if math.isnan(diff) else diff


def _compare_topic(name, msgtype, samples_a, samples_b):
    result = TopicComparison(name, msgtype)
    by_stamp = {}
    for stamp, values, empty in samples_b:
        by_stamp.setdefault(stamp, []).append((values, empty))
    diffs = {}
    for stamp, values_a, empty_a in samples_a:
        queue = by_stamp.get(stamp)
        if not queue:
            result.unmatched_a += 1
            continue
        values_b, empty_b = queue.pop(0)
        result.matched += 1
        mismatch = empty_a != empty_b or set(values_a) != set(values_b)
        for fname in FIELDS[msgtype]:
            joints_a = values_a.get(fname, {})
            joints_b = values_b.get(fname, {})
            if set(joints_a) != set(joints_b):
                mismatch = True
            for joint in joints_a:
                if joint in joints_b:
                    diffs.setdefault(fname, {}).setdefault(joint, []).append(
                        _difference(joints_a[joint], joints_b[joint]))
        result.layout_mismatches += int(mismatch)
    result.unmatched_b = sum(len(queue) for queue in by_stamp.values())
    for fname in FIELDS[msgtype]:
        for joint, values in diffs.get(fname, {}).items():
            array = np.asarray(values)
            with np.errstate(over='ignore', invalid='ignore'):
                rms = float(np.sqrt(np.mean(np.square(array))))
            result.fields.setdefault(fname, {})[joint] = FieldStats(
                len(array), float(array.max()), rms)
    return result
