"""Robot parameters of the two-link arm, loaded from YAML and validated."""

from dataclasses import asdict, dataclass, fields
import math
from typing import Optional, Sequence

from .yaml_file import read_yaml_file

#: Parameter names and their meaning (SI units); the order is the YAML order.
PARAMETER_DOCS = {
    'm1': 'mass of link 1 [kg]',
    'm2': 'mass of link 2 [kg]',
    'd1': 'length of link 1 along the joint-1 axis [m]',
    'a2': 'length of link 2 [m]',
    'g': 'gravitational acceleration along +z0 [m/s^2]',
    'link1_axial_inertia': ('moment of inertia of link 1 about the joint-1 axis [kg m^2]; '
                            '0 (default) means m1 d1^2 / 3 as in the paper'),
    'payload_mass': 'point mass at the tip of link 2 [kg]; 0: no payload',
    'payload_offset_x': 'payload position along x2 from the tip of link 2 [m]',
    'payload_offset_y': 'payload position along y2 from the tip of link 2 [m]',
}


class RobotParamsError(ValueError):
    """A robot parameter is missing, of the wrong type or physically invalid."""


@dataclass(frozen=True)
class RobotParams:
    """Masses, lengths and gravity of the paper's arm (Fig. 1), SI units."""

    m1: float = 1.0
    m2: float = 1.0
    d1: float = 1.0
    a2: float = 1.0
    g: float = 9.80665
    link1_axial_inertia: float = 0.0
    payload_mass: float = 0.0
    payload_offset_x: float = 0.0
    payload_offset_y: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise RobotParamsError(
                    f'robot parameter {f.name!r} must be a number, got {value!r}')
            value = float(value)
            object.__setattr__(self, f.name, value)
            if not math.isfinite(value):
                raise RobotParamsError(
                    f'robot parameter {f.name!r} must be finite, got {value!r}')
        for name in ('m1', 'm2', 'd1', 'a2'):
            if getattr(self, name) <= 0.0:
                raise RobotParamsError(
                    f'robot parameter {name!r} ({PARAMETER_DOCS[name]}) must be > 0, '
                    f'got {getattr(self, name)!r}')
        if self.g < 0.0:
            raise RobotParamsError(f"robot parameter 'g' must be >= 0, got {self.g!r}")
        if self.payload_mass < 0.0:
            raise RobotParamsError(
                f"robot parameter 'payload_mass' must be >= 0, got {self.payload_mass!r}")
        if self.link1_axial_inertia < 0.0:
            raise RobotParamsError(
                "robot parameter 'link1_axial_inertia' must be >= 0 "
                f'(0 selects m1 d1^2/3), got {self.link1_axial_inertia!r}')

    @classmethod
    def nonphysical(cls, **values: float) -> 'RobotParams':
        """
        Build parameters that may be physically impossible (negative masses or inertia).

        Only types and finiteness are checked; for users who explicitly allow such values.
        """
        params = object.__new__(cls)
        for f in fields(cls):
            value = values.get(f.name, f.default)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise RobotParamsError(
                    f'robot parameter {f.name!r} must be a finite number, got {value!r}')
            object.__setattr__(params, f.name, float(value))
        return params

    @property
    def i1(self) -> float:
        """Link 1's moment of inertia about the joint-1 axis (paper: m1 d1^2 / 3)."""
        if self.link1_axial_inertia != 0.0:
            return self.link1_axial_inertia
        return self.m1 * self.d1 ** 2 / 3.0

    @property
    def payload_radius(self) -> float:
        """Distance of the payload from the joint-2 axis [m]."""
        return math.hypot(self.a2 + self.payload_offset_x, self.payload_offset_y)

    @property
    def payload_angle(self) -> float:
        """Angle of the payload from the x2 axis, seen from joint 2 [rad]."""
        return math.atan2(self.payload_offset_y, self.a2 + self.payload_offset_x)

    def as_dict(self) -> dict:
        return asdict(self)


def robot_params_from_mapping(mapping: dict, source: str = 'robot parameters') -> RobotParams:
    """Build RobotParams from a flat mapping, refusing unknown keys."""
    if not isinstance(mapping, dict):
        raise RobotParamsError(f'{source}: expected a mapping of parameters, got {mapping!r}')
    known = set(PARAMETER_DOCS)
    unknown = sorted(set(mapping) - known)
    if unknown:
        raise RobotParamsError(
            f'{source}: unknown robot parameter(s) {unknown}; known: {sorted(known)}')
    try:
        return RobotParams(**mapping)
    except RobotParamsError as exc:
        raise RobotParamsError(f'{source}: {exc}') from None


def _find_robot_section(document, node_names):
    """Return the parameter dict of a ROS 2 params file, or the document itself if flat."""
    if isinstance(document, dict):
        for key in list(node_names) + ['/**']:
            section = document.get(key)
            if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
                return section['ros__parameters']
    return document


def read_robot_values(path: str, node_names: Sequence[str] = ('dynamics_node',)) -> dict:
    """
    Read the robot parameters of a ROS 2 params file (``/**: ros__parameters:``) or flat YAML.

    Returns the raw mapping, not yet validated (the inertia audit wants to see impossible
    values too). Keys that are other parameters of the package's nodes are skipped; any
    other key (a typo such as ``m_2``) is refused by name.
    """
    document = read_yaml_file(path, 'robot parameter file', RobotParamsError)
    section = _find_robot_section(document, node_names)
    if not isinstance(section, dict):
        raise RobotParamsError(f'robot parameter file {path!r}: expected a mapping')
    from ..node_parameters import ALL_PARAMETERS
    unknown = [k for k in section if k not in PARAMETER_DOCS and k not in ALL_PARAMETERS]
    if unknown:
        raise RobotParamsError(
            f'robot parameter file {path!r}: unknown key(s) {unknown}, which are neither '
            f'robot parameters ({", ".join(PARAMETER_DOCS)}) nor parameters of a node')
    values = {k: v for k, v in section.items() if k in PARAMETER_DOCS}
    if not values:
        raise RobotParamsError(
            f'robot parameter file {path!r} holds none of {sorted(PARAMETER_DOCS)}')
    return values


def load_robot_params(path: str,
                      node_names: Sequence[str] = ('dynamics_node',)) -> RobotParams:
    """Load and validate the robot parameters of a file (see :func:`read_robot_values`)."""
    return robot_params_from_mapping(read_robot_values(path, node_names),
                                     source=f'robot parameter file {path!r}')


def yaml_float(value: float) -> str:
    """Write ``value`` so that YAML 1.1 (PyYAML, rcl) reads it back as the same float."""
    text = repr(float(value))
    mantissa, _, exponent = text.partition('e')
    if '.' not in mantissa:
        mantissa += '.0'
    if exponent and exponent[0] not in '+-':
        exponent = '+' + exponent
    return f'{mantissa}e{exponent}' if exponent else mantissa


def dump_robot_params(params: RobotParams, path: Optional[str] = None,
                      comment: str = '') -> str:
    """Write params as a ROS 2 params file (``/**: ros__parameters:``); return the text."""
    lines = []
    for line in comment.splitlines():
        lines.append(f'# {line}' if line else '#')
    lines += ['/**:', '  ros__parameters:']
    for name in PARAMETER_DOCS:
        lines.append(f'    {name}: {yaml_float(getattr(params, name))}  # {PARAMETER_DOCS[name]}')
    text = '\n'.join(lines) + '\n'
    if path is not None:
        with open(path, 'w', encoding='utf-8') as stream:
            stream.write(text)
    return text
