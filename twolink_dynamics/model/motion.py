"""
The motion a trajectory node runs: a paper case and/or explicit start, goal and timing.

Plain Python, no ROS: trajectory_node takes these from its parameters, run_case from the
motion's params file, so both agree on the duration and so on the sample count N + 1.
"""

import math
from typing import NamedTuple, Optional, Sequence

from .bang_bang_profile import bang_bang_profile, duration_from_speed
from .paper_cases import PAPER_CASES


class MotionError(ValueError):
    """The motion's parameters do not describe one motion; the message names them."""


class Motion(NamedTuple):
    """Start and goal (one value per joint, [rad] or [m]) and the duration T [s]."""

    start: list
    goal: list
    duration: float

    def evaluate(self, t):
        """Return q, qd, qdd (N, n) of eqs. (3.5)-(3.9) at the times ``t`` [s]."""
        profile = bang_bang_profile(t, self.start, self.goal, self.duration)
        return profile.q, profile.qd, profile.qdd


def resolve_motion(case: str, start: Optional[Sequence[float]],
                   goal: Optional[Sequence[float]], duration: float, average_speed: float,
                   peak_speed: float, n: int = 2) -> Motion:
    """Start, goal ([rad] or [m], n joints) and T [s] from a paper case and/or parameters."""
    if case:
        if case not in PAPER_CASES:
            raise MotionError(f"parameter 'case' is {case!r}; known paper cases: "
                              f'{", ".join(PAPER_CASES)}')
        paper = PAPER_CASES[case]
        start = paper.start_positions if start is None else start
        goal = paper.goal_positions if goal is None else goal
    if start is None or goal is None:
        raise MotionError("set parameter 'case' (a paper case) or both "
                          "'start_positions' and 'goal_positions' [rad]")
    start, goal = list(start), list(goal)
    if len(start) != n or len(goal) != n:
        raise MotionError("parameters 'start_positions' and 'goal_positions' need one "
                          f'value per joint ({n}), got {start} and {goal}')
    if not all(math.isfinite(v) for v in start + goal):
        raise MotionError(f'start/goal positions must be finite, got {start} and {goal}')
    speeds = [s for s in (average_speed, peak_speed) if s > 0.0]
    if len(speeds) + (duration > 0.0) > 1:
        raise MotionError("set only one of 'duration', 'average_speed' and 'peak_speed'")
    try:
        if average_speed > 0.0:
            duration = duration_from_speed(start, goal, average_speed=average_speed)
        elif peak_speed > 0.0:
            duration = duration_from_speed(start, goal, peak_speed=peak_speed)
    except ValueError as exc:
        raise MotionError(f'cannot derive the duration: {exc}') from None
    if duration <= 0.0:
        if not case:
            raise MotionError("set 'duration' [s], 'average_speed' or 'peak_speed' [rad/s]")
        duration = PAPER_CASES[case].duration
    return Motion(start, goal, float(duration))


def motion_from_parameters(values: dict, n: Optional[int] = None) -> Motion:
    """Resolve a motion from a params-file mapping (``case``, ``start_positions``, ...)."""
    start, goal = values.get('start_positions'), values.get('goal_positions')
    if n is None:
        n = len(values.get('joint_names') or start or [0, 0])
    try:
        return resolve_motion(
            values.get('case', ''), start, goal, float(values.get('duration', 0.0)),
            float(values.get('average_speed', 0.0)), float(values.get('peak_speed', 0.0)), n)
    except (TypeError, ValueError) as exc:
        raise MotionError(str(exc)) from None
