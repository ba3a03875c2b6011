"""
Any serial arm (or open tree) from its URDF: the exact ACC/CENT/COR/GRV split for n joints.

Pinocchio parses the URDF and holds the rigid-body model.  Per sample, with ``M`` the joint
space inertia matrix, ``c`` the velocity terms and ``Gamma`` the Christoffel symbols of M::

    ACC = M(q) qdd        GRV = g(q)        TOTAL = RNEA(q, qd, qdd)
    CENT_i = sum_j Gamma_i,jj qd_j^2        COR = c(q, qd) - CENT

On the paper's arm these are the terms of (2.39)/(2.40); docs/urdf_model.md says why the split
is unique.  The batch and one-sample paths run the O(n) recursion of
:mod:`.spatial_split` (compiled with numba); mimic joints are computed by Pinocchio's n + 3
passes per sample (:meth:`UrdfChainModel.reference_split`), exact and slower.

Joint angles are plain angles for every joint, continuous ones included (Pinocchio stores
those as cos/sin; :meth:`UrdfChainModel.pinocchio_configuration` converts).  Joints not
named in ``joint_names`` are locked at ``locked_positions`` (default 0); a mimic joint
follows its master, ``q = multiplier * q_master + offset``, also when the master is locked.
"""

import math
import os
import threading
from typing import Dict, Mapping, Optional, Sequence, Tuple, Union
import xml.etree.ElementTree as ElementTree

import numpy as np
from numpy.typing import ArrayLike
import pinocchio as pin

from . import spatial_split
from .dynamics_model import DynamicsModel, OneSampleSplit
from .torque_split import TorqueSplit

__all__ = ['RobotDescriptionError', 'UrdfChainModel', 'check_urdf_tree']

_REVOLUTE = ('JointModelRX', 'JointModelRY', 'JointModelRZ', 'JointModelRevoluteUnaligned',
             'JointModelRUBX', 'JointModelRUBY', 'JointModelRUBZ',
             'JointModelRevoluteUnboundedUnaligned')
_PRISMATIC = ('JointModelPX', 'JointModelPY', 'JointModelPZ', 'JointModelPrismaticUnaligned')
_AXES = {'X': (1.0, 0.0, 0.0), 'Y': (0.0, 1.0, 0.0), 'Z': (0.0, 0.0, 1.0)}
_REFUSED = {'JointModelFreeFlyer': 'floating', 'JointModelPlanar': 'planar'}

LockedPositions = Union[Mapping[str, float], Sequence[float], None]


class RobotDescriptionError(ValueError):
    """A robot description (URDF) or its options cannot be used; the message says why."""


def _one_line(text) -> str:
    return ' '.join(str(text).split())


def _finite_vector(value, length, what, source) -> np.ndarray:
    try:
        vector = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise RobotDescriptionError(
            f'{source}: {what} must be {length} numbers, got {value!r}') from None
    if vector.shape != (length,):
        raise RobotDescriptionError(
            f'{source}: {what} must be {length} numbers, got {vector.size}: {value!r}')
    if not np.all(np.isfinite(vector)):
        raise RobotDescriptionError(f'{source}: {what} must be finite, got {vector.tolist()}')
    return vector


def check_urdf_tree(text: str, source: str = 'robot_description') -> str:
    """Refuse malformed XML and link graphs that are not a tree; return the robot's name."""
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as exc:
        raise RobotDescriptionError(f'{source}: malformed XML: {_one_line(exc)}') from None
    if root.tag != 'robot':
        raise RobotDescriptionError(
            f'{source}: not a URDF: the root element is <{root.tag}>, not <robot>')
    links = [link.get('name') for link in root.findall('link')]
    parent_of = {}
    for joint in root.findall('joint'):
        name = joint.get('name')
        parent, child = joint.find('parent'), joint.find('child')
        if parent is None or child is None:
            raise RobotDescriptionError(f'{source}: joint {name!r} lacks <parent> or <child>')
        child_link = child.get('link')
        if child_link in parent_of:
            raise RobotDescriptionError(
                f'{source}: closed kinematic chain: link {child_link!r} is the child of joints '
                f'{parent_of[child_link][0]!r} and {name!r}; only open chains are supported')
        parent_of[child_link] = (name, parent.get('link'))
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        raise RobotDescriptionError(
            f'{source}: the links must form one tree with one root link, found roots '
            f'{roots}; a closed kinematic chain is not supported')
    return root.get('name', '')


class UrdfChainModel(DynamicsModel):
    """Inverse dynamics of the computed joints of a URDF, split exactly by effect."""

    def __init__(self, urdf_text: str, joint_names: Optional[Sequence[str]] = None,
                 locked_positions: LockedPositions = None,
                 gravity: Optional[Sequence[float]] = None,
                 source: str = 'robot_description') -> None:
        """Build the model of ``urdf_text``; see :meth:`from_urdf_string` for the arguments."""
        if not isinstance(urdf_text, str) or not urdf_text.strip():
            raise RobotDescriptionError(f'{source}: the URDF text is empty')
        self.source = source
        self.robot_name = check_urdf_tree(urdf_text, source)
        try:
            full = pin.buildModelFromXML(urdf_text)
            with_mimic = pin.buildModelFromXML(urdf_text, True)
        except (ValueError, RuntimeError) as exc:
            raise RobotDescriptionError(
                f'{source}: Pinocchio cannot read the URDF: {_one_line(exc)}') from None
        for k in range(1, full.njoints):
            kind = _REFUSED.get(full.joints[k].shortname())
            if kind:
                raise RobotDescriptionError(
                    f'{source}: joint {full.names[k]!r} is a {kind} joint; only revolute, '
                    f'continuous, prismatic and fixed joints are supported')
            inertia = full.inertias[k]
            if not (math.isfinite(inertia.mass) and np.all(np.isfinite(inertia.lever))
                    and np.all(np.isfinite(inertia.inertia))):
                raise RobotDescriptionError(
                    f'{source}: the inertia of the body moved by joint {full.names[k]!r} is '
                    f'not finite')
        self._full = full
        self.mimic_joints = self._read_mimic(with_mimic, source)
        movable = tuple(full.names[k] for k in range(1, full.njoints))
        if joint_names is None:
            names = tuple(name for name in movable if name not in self.mimic_joints)
        else:
            names = self._check_joint_names(joint_names, movable, source)
        if not names:
            raise RobotDescriptionError(f'{source}: the URDF has no movable joint to compute')
        self._joint_names = names
        self.locked_joints = self._locked_values(movable, locked_positions, source)
        self.gravity = tuple(float(v) for v in (
            full.gravity.linear if gravity is None
            else _finite_vector(gravity, 3, 'gravity', source)))
        self._build_reduced_model()
        self._build_kernel()

    # -- construction -------------------------------------------------------------------

    @classmethod
    def from_urdf_string(cls, text: str, joint_names: Optional[Sequence[str]] = None,
                         locked_positions: LockedPositions = None,
                         gravity: Optional[Sequence[float]] = None,
                         source: str = 'robot_description') -> 'UrdfChainModel':
        """
        Build the model from URDF text (as robot_state_publisher takes it).

        ``joint_names``: the computed joints, in the order of the arrays; default: the URDF's
        movable joints that are not mimic joints, in tree order.  ``locked_positions``:
        positions [rad or m] of the other movable non-mimic joints, a mapping name -> value
        or a list in tree order; default 0.  ``gravity``: gravitational acceleration in the
        URDF's root frame [m/s^2]; default (0, 0, -9.81).  ``source``: what the messages
        call the description (a path, a parameter).  Raises :class:`RobotDescriptionError`
        with a one-line message saying what is wrong.
        """
        return cls(text, joint_names, locked_positions, gravity, source)

    @classmethod
    def from_urdf_file(cls, path: str, joint_names: Optional[Sequence[str]] = None,
                       locked_positions: LockedPositions = None,
                       gravity: Optional[Sequence[float]] = None) -> 'UrdfChainModel':
        """Build the model from a URDF file; arguments as :meth:`from_urdf_string`."""
        try:
            with open(path, 'r', encoding='utf-8') as stream:
                text = stream.read()
        except (OSError, UnicodeDecodeError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
            raise RobotDescriptionError(
                f'cannot read URDF file {os.fspath(path)!r}: {_one_line(reason)}') from None
        return cls(text, joint_names, locked_positions, gravity, f'URDF file {path!r}')

    @staticmethod
    def _read_mimic(with_mimic, source) -> Dict[str, Tuple[str, float, float]]:
        mimic = {}
        for follower, master in zip(with_mimic.mimicking_joints, with_mimic.mimicked_joints):
            joint = with_mimic.joints[follower].extract()
            mimic[with_mimic.names[follower]] = (with_mimic.names[master],
                                                 float(joint.scaling), float(joint.offset))
        for name, (master, _, _) in mimic.items():
            if master in mimic:
                raise RobotDescriptionError(
                    f'{source}: mimic joint {name!r} follows {master!r}, which is itself a '
                    f'mimic joint; name the first joint of the chain as the master')
        return mimic

    def _check_joint_names(self, joint_names, movable, source):
        if isinstance(joint_names, str):
            raise RobotDescriptionError(
                f'{source}: joint_names must be a list of names, got the string '
                f'{joint_names!r}')
        names = tuple(joint_names)
        for name in names:
            if not isinstance(name, str):
                raise RobotDescriptionError(
                    f'{source}: joint names must be strings, got {name!r}')
            if name in self.mimic_joints:
                raise RobotDescriptionError(
                    f'{source}: joint {name!r} is a mimic joint of '
                    f'{self.mimic_joints[name][0]!r}; name its master instead')
            if name not in movable:
                fixed = (self._full.existFrame(name) and self._full.frames[
                    self._full.getFrameId(name)].type == pin.FrameType.FIXED_JOINT)
                what = 'is a fixed joint of' if fixed else 'is not a movable joint in'
                raise RobotDescriptionError(
                    f'{source}: joint {name!r} {what} the URDF; movable joints: '
                    f'{", ".join(movable)}')
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise RobotDescriptionError(f'{source}: joint_names repeats {duplicates}')
        return names

    def _locked_values(self, movable, locked_positions, source) -> Dict[str, float]:
        locked = [name for name in movable
                  if name not in self._joint_names and name not in self.mimic_joints]
        values = dict.fromkeys(locked, 0.0)
        if isinstance(locked_positions, Mapping):
            for name, value in locked_positions.items():
                if name not in values:
                    raise RobotDescriptionError(
                        f'{source}: locked_positions names {name!r}, which is not a locked '
                        f'joint; locked joints: {", ".join(locked) or "none"}')
                values[name] = float(_finite_vector([value], 1, f'locked position of {name!r}',
                                                    source)[0])
        elif locked_positions is not None:
            vector = np.asarray(locked_positions, dtype=object).ravel()
            if vector.size != len(locked):
                raise RobotDescriptionError(
                    f'{source}: locked_positions has {vector.size} values but '
                    f'{len(locked)} joints are locked ({", ".join(locked) or "none"})')
            vector = _finite_vector(list(vector), len(locked), 'locked_positions', source)
            values = dict(zip(locked, vector.tolist()))
        for name, (master, multiplier, offset) in self.mimic_joints.items():
            if master in values:
                values[name] = multiplier * values[master] + offset
        return values

    def _build_reduced_model(self) -> None:
        full = self._full
        reference = pin.neutral(full)
        for name, value in self.locked_joints.items():
            joint = full.joints[full.getJointId(name)]
            reference[joint.idx_q:joint.idx_q + joint.nq] = (
                [math.cos(value), math.sin(value)] if joint.nq == 2 else [value])
        lock = [full.getJointId(name) for name in self.locked_joints]
        model = pin.buildReducedModel(full, lock, reference) if lock else pin.Model(full)
        model.gravity.linear = np.array(self.gravity)
        self._model = model
        self._data = model.createData()
        self._model_no_gravity = pin.Model(model)
        self._model_no_gravity.gravity.linear = np.zeros(3)
        self._data_no_gravity = self._model_no_gravity.createData()
        column = {name: i for i, name in enumerate(self._joint_names)}
        self._velocity_map = np.zeros((model.nv, self.n))    # v_model = map @ qd
        self._angle_offset = np.zeros(model.nv)
        self._two_coordinate = np.zeros(model.nv, dtype=bool)
        for k in range(1, model.njoints):
            name, joint = model.names[k], model.joints[k]
            if name in column:
                self._velocity_map[joint.idx_v, column[name]] = 1.0
            else:
                master, multiplier, offset = self.mimic_joints[name]
                self._velocity_map[joint.idx_v, column[master]] = multiplier
                self._angle_offset[joint.idx_v] = offset
            self._two_coordinate[joint.idx_v] = joint.nq == 2

    def _build_kernel(self) -> None:
        model = self._model
        self._tree = None
        if self.mimic_joints.keys() - self.locked_joints.keys() or not spatial_split.COMPILED:
            return
        kinds, parents, columns, axes = [], [], [], []
        for k in range(1, model.njoints):
            joint = model.joints[k]
            short = joint.shortname()
            if short not in _REVOLUTE and short not in _PRISMATIC:
                return
            kinds.append(spatial_split.REVOLUTE if short in _REVOLUTE
                         else spatial_split.PRISMATIC)
            parents.append(model.parents[k] - 1)
            columns.append(self._joint_names.index(model.names[k]))
            axes.append(np.asarray(joint.extract().axis, dtype=float) if 'Unaligned' in short
                        else _AXES[short[-1]])
        placements = [model.jointPlacements[k] for k in range(1, model.njoints)]
        bodies = [model.inertias[k] for k in range(1, model.njoints)]
        self._tree = spatial_split.pack_tree(
            kinds, parents, columns, axes, [p.rotation for p in placements],
            [p.translation for p in placements], [b.mass for b in bodies],
            [b.lever for b in bodies], [b.inertia for b in bodies])
        self._gravity_array = np.array(self.gravity)
        self._one_lock = threading.Lock()
        self._one_state = np.zeros((3, self.n))
        self._one_work = np.zeros(spatial_split.workspace_size(self.n))
        self._one_out = np.zeros((5, self.n))
        self.split_one([0.0] * self.n, [0.0] * self.n, [0.0] * self.n)   # compile or load

    # -- the interface ------------------------------------------------------------------

    @property
    def joint_names(self) -> Tuple[str, ...]:
        """Return the computed joints, in the order of the arrays."""
        return self._joint_names

    @property
    def uses_compiled_kernel(self) -> bool:
        """Return True when split and split_one run the O(n) recursion of :mod:`.spatial_split`."""
        return self._tree is not None

    def _states(self, q, qd, qdd):
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        qdd = np.asarray(qdd, dtype=float)
        if q.shape[-1:] != (self.n,) or qd.shape != q.shape or qdd.shape != q.shape:
            raise ValueError(
                f'q, qd and qdd must have the same shape (..., {self.n}), got {q.shape}, '
                f'{qd.shape}, {qdd.shape}')
        return q, qd, qdd

    def split(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> TorqueSplit:
        """Split states given as arrays of shape (..., n) (joint_names order)."""
        q, qd, qdd = self._states(q, qd, qdd)
        if self._tree is None:
            return self.reference_split(q, qd, qdd)
        rows = (-1, self.n)
        parts = spatial_split.split_batch(
            np.ascontiguousarray(q.reshape(rows)), np.ascontiguousarray(qd.reshape(rows)),
            np.ascontiguousarray(qdd.reshape(rows)), self._tree[0], self._tree[1],
            self._gravity_array)
        return TorqueSplit(*(part.reshape(q.shape) for part in parts))

    def split_one(self, q: Sequence[float], qd: Sequence[float],
                  qdd: Sequence[float]) -> OneSampleSplit:
        """Split one state; five tuples of n floats in PARTS order (the node's path)."""
        if self._tree is None:
            parts = self.reference_split(q, qd, qdd)
            return tuple(tuple(part.tolist()) for part in parts)
        n = self.n
        if len(q) != n or len(qd) != n or len(qdd) != n:
            raise ValueError(f'q, qd and qdd must each hold {n} values, got {len(q)}, '
                             f'{len(qd)}, {len(qdd)}')
        with self._one_lock:
            state = self._one_state
            state[0] = q
            state[1] = qd
            state[2] = qdd
            spatial_split.split_single_into(state, self._tree[0], self._tree[1],
                                            self._gravity_array, self._one_work, self._one_out)
            return tuple(map(tuple, self._one_out.tolist()))

    def _limits(self, values, index_of):
        out = []
        for name in self._joint_names:
            joint = self._full.joints[self._full.getJointId(name)]
            value = float(values[index_of(joint)])
            out.append(value if math.isfinite(value) and value > 0.0 else math.inf)
        return tuple(out)

    @property
    def effort_limits(self) -> Tuple[float, ...]:
        """Return the URDF's ``<limit effort>`` per joint; inf when absent (Pinocchio reads 0)."""
        return self._limits(self._full.effortLimit, lambda joint: joint.idx_v)

    @property
    def velocity_limits(self) -> Tuple[float, ...]:
        """Return the URDF's ``<limit velocity>`` per joint; inf when absent."""
        return self._limits(self._full.velocityLimit, lambda joint: joint.idx_v)

    @property
    def position_limits(self) -> Tuple[Tuple[float, float], ...]:
        """Return the URDF's (lower, upper) per joint; (-inf, inf) for continuous joints."""
        out = []
        for name in self._joint_names:
            joint = self._full.joints[self._full.getJointId(name)]
            if joint.nq != 1:
                out.append((-math.inf, math.inf))
                continue
            lower = float(self._full.lowerPositionLimit[joint.idx_q])
            upper = float(self._full.upperPositionLimit[joint.idx_q])
            out.append((lower if math.isfinite(lower) else -math.inf,
                        upper if math.isfinite(upper) else math.inf))
        return tuple(out)

    def describe(self) -> str:
        """Name the robot, its computed and locked joints, gravity and the engine."""
        text = (f'URDF {self.robot_name!r} ({self.source}), {self.n} joints: '
                f'{", ".join(self._joint_names)}')
        if self.locked_joints:
            text += '; locked: ' + ', '.join(f'{name}={value:g}'
                                             for name, value in self.locked_joints.items())
        following = [name for name in self.mimic_joints if name not in self.locked_joints]
        if following:
            text += '; mimic: ' + ', '.join(f'{name} follows {self.mimic_joints[name][0]}'
                                            for name in following)
        engine = ('O(n) split compiled by numba' if self._tree is not None
                  else 'Pinocchio, n + 3 passes per sample')
        gravity = ', '.join(f'{v:g}' for v in self.gravity)
        return f'{text}; gravity ({gravity}) m/s^2; {engine}'

    # -- Pinocchio: the definition, and what the tests and tools need --------------------

    @property
    def pinocchio_model(self) -> 'pin.Model':
        """Return the reduced Pinocchio model (locked joints removed; gravity set)."""
        return self._model

    @property
    def velocity_map(self) -> np.ndarray:
        """Return the matrix (model nv, n) that maps qd to the model's velocities."""
        return self._velocity_map.copy()

    def pinocchio_configuration(self, q: ArrayLike) -> np.ndarray:
        """Return Pinocchio's configuration vector of the angles ``q`` (n,)."""
        angles = self._velocity_map @ np.asarray(q, dtype=float) + self._angle_offset
        out = []
        for angle, two in zip(angles, self._two_coordinate):
            out.extend((math.cos(angle), math.sin(angle)) if two else (angle,))
        return np.array(out)

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Return M(q) (n, n) of the computed joints (Pinocchio's CRBA, mimic joints mapped)."""
        a = self._velocity_map
        m = pin.crba(self._model, self._data, self.pinocchio_configuration(q))
        m = np.triu(m) + np.triu(m, 1).T
        return a.T @ m @ a

    def potential_energy(self, q: ArrayLike) -> float:
        """Return the potential energy of gravity [J] at ``q`` (Pinocchio's convention)."""
        return float(pin.computePotentialEnergy(self._model, self._data,
                                                self.pinocchio_configuration(q)))

    def reference_split(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> TorqueSplit:
        """
        Split by the definitions with Pinocchio: n + 3 passes per sample (slow, exact).

        GRV by computeGeneralizedGravity; ACC, c and each probe ``qd_j e_j`` by RNEA
        without gravity; TOTAL by RNEA.  Mimic joints are mapped by :attr:`velocity_map`.
        """
        q, qd, qdd = self._states(q, qd, qdd)
        shape = q.shape
        q, qd, qdd = (x.reshape(-1, self.n) for x in (q, qd, qdd))
        a = self._velocity_map
        model, data = self._model, self._data
        free, free_data = self._model_no_gravity, self._data_no_gravity
        zero = np.zeros(model.nv)
        out = np.empty((5,) + q.shape)
        for t in range(q.shape[0]):
            config = self.pinocchio_configuration(q[t])
            velocity = a @ qd[t]
            acceleration = a @ qdd[t]
            out[3, t] = a.T @ pin.computeGeneralizedGravity(model, data, config)
            out[0, t] = a.T @ pin.rnea(free, free_data, config, zero, acceleration)
            velocity_terms = a.T @ pin.rnea(free, free_data, config, velocity, zero)
            cent = np.zeros(self.n)
            for j in range(self.n):
                cent += a.T @ pin.rnea(free, free_data, config, a[:, j] * qd[t, j], zero)
            out[1, t] = cent
            out[2, t] = velocity_terms - cent
            out[4, t] = a.T @ pin.rnea(model, data, config, velocity, acceleration)
        return TorqueSplit(*(part.reshape(shape) for part in out))
