"""
PD plus torque feedforward, with inputs matched by stamp and a hold when one goes stale.

No ROS here: the effort controller node and the offline study feed the same
:class:`EffortController`. Per joint,

    effort = kp (q_des - q) + kd (qd_des - qd) + feedforward

Matching, for a joint state stamped ``t``:

- the setpoint is the newest one stamped at or before ``t``, its position moved on by its
  velocity times the age (so 100 Hz setpoints serve a 1 kHz loop); it is stale when it is
  older than ``t - max_age`` (none at all counts as missing);
- the feedforward is the one stamped like that setpoint (dynamics_node copies the setpoint's
  stamp), else the newest one before it; it is stale when it is more than ``max_age`` older
  than the setpoint, and only used when ``use_feedforward`` is on.

When the setpoint or (with ``use_feedforward``) the feedforward is missing or stale, the arm
is held: the target becomes the measured position at the moment the hold began, the target
velocity 0 and the feedforward 0, so old data never drives the arm. Tracking resumes when
fresh inputs arrive again. Each transition is reported once through ``on_event``.
"""

from collections import deque
import math
from typing import Any, Callable, Iterable, NamedTuple, Optional, Sequence, Tuple

#: Why the controller is holding, or 'tracking'.
STATES = ('tracking', 'no_setpoint', 'stale_setpoint', 'no_feedforward', 'stale_feedforward')


class Command(NamedTuple):
    """Effort [N m] per joint, the feedforward part used, and the controller state."""

    effort: tuple
    feedforward: tuple
    state: str


def pd_feedforward(kp: Sequence[float], kd: Sequence[float], q_des: Sequence[float],
                   qd_des: Sequence[float], q: Sequence[float], qd: Sequence[float],
                   feedforward: Sequence[float]) -> Tuple[float, ...]:
    """Return ``kp (q_des - q) + kd (qd_des - qd) + feedforward`` per joint (a tuple)."""
    return tuple(p * (qs - qm) + d * (vs - vm) + f
                 for p, d, qs, qm, vs, vm, f in zip(kp, kd, q_des, q, qd_des, qd, feedforward))


class StampedBuffer:
    """The last ``depth`` samples of one input, in stamp order (integer ns)."""

    def __init__(self, depth: int = 4000):
        self._items = deque(maxlen=int(depth))

    def __len__(self):
        return len(self._items)

    def clear(self) -> None:
        self._items.clear()

    def add(self, stamp_ns: int, value: Any) -> None:
        """Store a sample; one stamped earlier than the newest restarts the buffer."""
        if self._items and stamp_ns < self._items[-1][0]:
            self._items.clear()
        elif self._items and stamp_ns == self._items[-1][0]:
            self._items.pop()
        self._items.append((int(stamp_ns), value))

    def newest(self) -> Optional[Tuple[int, Any]]:
        return self._items[-1] if self._items else None

    def at_or_before(self, stamp_ns: int) -> Optional[Tuple[int, Any]]:
        """Return the newest ``(stamp_ns, value)`` stamped at or before ``stamp_ns``, or None."""
        for item in reversed(self._items):
            if item[0] <= stamp_ns:
                return item
        return None


def joint_vector(name: str, values: Optional[Iterable[float]], n: Optional[int] = None,
                 low: float = -math.inf, default: Optional[float] = None) -> tuple:
    """
    Return one finite float >= ``low`` per joint (``n`` of them when given), as a tuple.

    ``values`` None or empty: ``default`` on every joint (when there is one). ValueError
    (naming ``name``) otherwise.
    """
    values = [] if values is None else list(values)
    if not values and default is not None and n is not None:
        values = [default] * n
    try:
        values = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ValueError(f'{name} needs finite numbers, got {values!r}') from None
    if not values or (n is not None and len(values) != n) or not all(
            math.isfinite(v) and v >= low for v in values):
        count = f'{n} ' if n is not None else ''
        bound = f' >= {low:g}' if math.isfinite(low) else ''
        raise ValueError(f'{name} needs {count}finite values{bound} (one per joint), got '
                         f'{list(values)}')
    return values


class EffortController:
    """PD on the joint-state error plus feedforward, with stamp matching and staleness."""

    def __init__(self, kp: Sequence[float], kd: Sequence[float], use_feedforward: bool = True,
                 max_age: float = 0.05,
                 on_event: Optional[Callable[[str, str], None]] = None,
                 n: Optional[int] = None):
        """Take one gain per joint (``n`` joints, default: as many as ``kp`` has)."""
        self.kp = joint_vector('kp', kp, n, 0.0)
        self.kd = joint_vector('kd', kd, len(self.kp), 0.0)
        self.n = len(self.kp)
        self._zero = (0.0,) * self.n
        if not (math.isfinite(max_age) and max_age > 0.0):
            raise ValueError(f'max_age must be > 0, got {max_age!r}')
        self.use_feedforward = bool(use_feedforward)
        self.max_age_ns = int(round(max_age * 1e9))
        self.setpoints = StampedBuffer()
        self.feedforwards = StampedBuffer()
        self.state = None
        self.hold_position = None
        self._on_event = on_event or (lambda state, text: None)
        self.counts = dict.fromkeys(STATES, 0)

    def add_setpoint(self, stamp_ns: int, q: Sequence[float], qd: Sequence[float]) -> None:
        """Store a setpoint: position [rad] and velocity [rad/s] in joint order."""
        self.setpoints.add(stamp_ns, (tuple(q), tuple(qd)))

    def add_feedforward(self, stamp_ns: int, effort: Sequence[float]) -> None:
        """Store a feedforward effort [N m] in joint order, stamped like its setpoint."""
        self.feedforwards.add(stamp_ns, tuple(effort))

    def _inputs(self, stamp_ns):
        """Return (state, setpoint item, feedforward value) for a joint state at ``stamp_ns``."""
        setpoint = self.setpoints.at_or_before(stamp_ns)
        if setpoint is None:
            return 'no_setpoint', None, None
        if stamp_ns - setpoint[0] > self.max_age_ns:
            return 'stale_setpoint', setpoint, None
        if not self.use_feedforward:
            return 'tracking', setpoint, self._zero
        feedforward = self.feedforwards.at_or_before(setpoint[0])
        if feedforward is None:
            return 'no_feedforward', setpoint, None
        if setpoint[0] - feedforward[0] > self.max_age_ns:
            return 'stale_feedforward', setpoint, None
        return 'tracking', setpoint, feedforward[1]

    def _describe(self, state, stamp_ns, setpoint):
        age = '' if setpoint is None else (
            f' (the newest is {(stamp_ns - setpoint[0]) * 1e-9:.3f} s old)')
        texts = {
            'tracking': 'tracking the setpoints' + (
                ' with feedforward' if self.use_feedforward else ' (PD only)'),
            'no_setpoint': 'no joint setpoint stamped at or before the joint state: holding '
                           'position with zero feedforward',
            'stale_setpoint': f'joint setpoints stopped arriving{age}: holding position '
                              'with zero feedforward',
            'no_feedforward': 'no feedforward_effort received for the current setpoint: '
                              'holding position with zero feedforward',
            'stale_feedforward': 'feedforward_effort stopped arriving (newest is more than '
                                 f'{self.max_age_ns * 1e-9:.3f} s older than the setpoint): '
                                 'holding position with zero feedforward',
        }
        return texts[state]

    def input_state(self, stamp_ns: int) -> str:
        """Return the state (one of :data:`STATES`) a joint state at ``stamp_ns`` would get."""
        return self._inputs(stamp_ns)[0]

    def update(self, stamp_ns: int, q: Sequence[float], qd: Sequence[float]) -> Command:
        """Return the command for the joint state (position, velocity) stamped ``stamp_ns``."""
        q = tuple(float(v) for v in q)
        qd = tuple(float(v) for v in qd)
        state, setpoint, feedforward = self._inputs(stamp_ns)
        if state != self.state:
            if state != 'tracking':
                self.hold_position = q
            self._on_event(state, self._describe(state, stamp_ns, setpoint))
            self.state = state
        elif state != 'tracking' and self.hold_position is None:
            self.hold_position = q
        self.counts[state] += 1
        if state == 'tracking':
            (q_sp, qd_des) = setpoint[1]
            ahead = (stamp_ns - setpoint[0]) * 1e-9
            q_des = tuple(p + v * ahead for p, v in zip(q_sp, qd_des))
            self.hold_position = None
        else:
            q_des, qd_des, feedforward = self.hold_position, self._zero, self._zero
        effort = pd_feedforward(self.kp, self.kd, q_des, qd_des, q, qd, feedforward)
        return Command(effort, tuple(feedforward), state)
