"""
The one interface of the package's inverse-dynamics models, and the paper's arm behind it.

Every model splits the joint torques of a state ``(q, qd, qdd)`` by effect::

    tau = M(q) qdd + c(q, qd) + g(q)
    ACC = M(q) qdd,  GRV = g(q),
    CENT_i = sum_j Gamma_i,jj qd_j^2,  COR = c(q, qd) - CENT,  TOTAL = tau

(``Gamma`` the Christoffel symbols of ``M``); on the paper's arm these are the terms of
(2.39)/(2.40).  Nodes, tools and bags use only :class:`DynamicsModel`, so a new kind of model
is one new file.
"""

from abc import ABC, abstractmethod
import math
from typing import Sequence, Tuple

from numpy.typing import ArrayLike

from .robot_params import RobotParams
from .torque_split import PARTS, torque_split, torque_split_one, TorqueSplit

__all__ = ['DynamicsModel', 'OneSampleSplit', 'PARTS', 'PaperArmModel', 'TorqueSplit']

#: The one-sample result: five tuples of n floats in the order of :data:`PARTS`.
OneSampleSplit = Tuple[Tuple[float, ...], Tuple[float, ...], Tuple[float, ...],
                       Tuple[float, ...], Tuple[float, ...]]


class DynamicsModel(ABC):
    """Inverse dynamics of an n-joint arm, split into ACC, CENT, COR, GRV and TOTAL [N m]."""

    @property
    @abstractmethod
    def joint_names(self) -> Tuple[str, ...]:
        """Return the computed joints' names; the last axis of every array is in this order."""

    @property
    def n(self) -> int:
        """Return the number of computed joints."""
        return len(self.joint_names)

    @abstractmethod
    def split(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> TorqueSplit:
        """Split the torques of states given as arrays of shape (..., n), vectorised."""

    @abstractmethod
    def split_one(self, q: Sequence[float], qd: Sequence[float],
                  qdd: Sequence[float]) -> OneSampleSplit:
        """Split one state (sequences of n floats): five tuples of n floats, PARTS order."""

    @property
    def effort_limits(self) -> Tuple[float, ...]:
        """Return the largest |torque| [N m] (force [N], prismatic) per joint; inf if unknown."""
        return (math.inf,) * self.n

    @property
    def velocity_limits(self) -> Tuple[float, ...]:
        """Return the largest |velocity| [rad/s or m/s] per joint; inf when unknown."""
        return (math.inf,) * self.n

    @property
    def position_limits(self) -> Tuple[Tuple[float, float], ...]:
        """Return (lower, upper) position [rad or m] per joint; (-inf, inf) when unknown."""
        return ((-math.inf, math.inf),) * self.n

    @abstractmethod
    def describe(self) -> str:
        """One line for logs: what the model is and which joints it computes."""


class PaperArmModel(DynamicsModel):
    """The paper's two-link arm, closed form (2.39)/(2.40) (:mod:`.torque_split`), exactly."""

    def __init__(self, params: RobotParams,
                 joint_names: Sequence[str] = ('joint1', 'joint2')) -> None:
        names = tuple(joint_names)
        if len(names) != 2 or not all(isinstance(name, str) and name for name in names) \
                or names[0] == names[1]:
            raise ValueError(f'the paper arm needs two different joint names, got {names!r}')
        self.params = params
        self._joint_names = names

    @property
    def joint_names(self) -> Tuple[str, ...]:
        """Return the names of joint 1 (vertical axis) and joint 2 (horizontal axis)."""
        return self._joint_names

    def split(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> TorqueSplit:
        """Evaluate (2.39)/(2.40) over arrays of shape (..., 2)."""
        return torque_split(self.params, q, qd, qdd)

    def split_one(self, q: Sequence[float], qd: Sequence[float],
                  qdd: Sequence[float]) -> OneSampleSplit:
        """Evaluate (2.39)/(2.40) for one state with plain floats."""
        return torque_split_one(self.params, q, qd, qdd)

    def describe(self) -> str:
        """Name the model, its joints and its parameters."""
        p = self.params
        text = (f'paper arm, closed form (2.39)/(2.40), joints {", ".join(self._joint_names)}: '
                f'm1={p.m1:g} kg, m2={p.m2:g} kg, d1={p.d1:g} m, a2={p.a2:g} m, g={p.g:g} m/s^2, '
                f'I1={p.i1:g} kg m^2')
        if p.payload_mass > 0.0:
            text += (f', payload {p.payload_mass:g} kg at ({p.payload_offset_x:g}, '
                     f'{p.payload_offset_y:g}) m from the tip')
        return text
