"""
The paper's runs (section 3, Figs. 5-38) as motions of the bang-bang profile.

Angles as printed in the paper, in degrees; durations follow the paper's stated 15 deg/s
average speed (9 s for fig05 and 6 s for fig22 are stated in the text).
"""

import math
from typing import List, NamedTuple, Tuple


class PaperCase(NamedTuple):
    """One run of the paper: start and goal angles [deg] of (joint 1, joint 2), duration [s]."""

    name: str
    start_deg: Tuple[float, float]
    goal_deg: Tuple[float, float]
    duration: float
    figures: str

    @property
    def start_positions(self) -> List[float]:
        """Start angles in rad."""
        return [math.radians(v) for v in self.start_deg]

    @property
    def goal_positions(self) -> List[float]:
        """Goal angles in rad."""
        return [math.radians(v) for v in self.goal_deg]

    @property
    def moving_joint(self) -> int:
        """Index of the joint with the largest travel (joint 1 on ties, as the paper plots)."""
        travel = [abs(g - s) for s, g in zip(self.start_deg, self.goal_deg)]
        return 0 if travel[0] >= travel[1] else 1


PAPER_CASES = {case.name: case for case in (
    PaperCase('fig05', (0.0, -90.0), (0.0, 45.0), 9.0, '5-9'),
    PaperCase('fig10', (-45.0, -90.0), (45.0, -90.0), 6.0, '10-12'),
    PaperCase('fig13', (-45.0, -45.0), (45.0, -45.0), 6.0, '13-15'),
    PaperCase('fig16', (-45.0, 0.0), (45.0, 0.0), 6.0, '16-18'),
    PaperCase('fig19', (-45.0, 30.0), (45.0, 30.0), 6.0, '19-21'),
    PaperCase('fig22', (-45.0, -45.0), (45.0, 45.0), 6.0, '22-25'),
    PaperCase('fig26', (-45.0, 45.0), (45.0, -45.0), 6.0, '26-27'),
    PaperCase('fig28', (-10.0, 10.0), (20.0, 40.0), 2.0, '28-31'),
    PaperCase('fig32', (-10.0, -40.0), (20.0, -10.0), 2.0, '32-35'),
    PaperCase('fig36', (5.0, -40.0), (20.0, -25.0), 1.0, '36-38'),
)}

#: Peak and average joint speed of the paper's runs [deg/s].
PAPER_PEAK_SPEED_DEG = 30.0
PAPER_AVERAGE_SPEED_DEG = 15.0
