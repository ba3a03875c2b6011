"""
A MuJoCo model of an arm built from its URDF, and an offline simulation loop.

No ROS here. MuJoCo reads the URDF itself (its own parser, not Pinocchio's); the paper's arm
is the URDF that ``write_urdf`` generates from its RobotParams (config/paper_arm.urdf for the
default parameters), so the paper's arm and any other arm take the same path:

- visuals, collisions and mimic tags are stripped and the compiler keeps the URDF's inertias
  (no inertia from geometry, no fusing of fixed links, no balancing); there is no contact;
- joints the model does not simulate (``locked_positions`` of :class:`UrdfChainModel`) are
  welded at their positions; the simulated joints have no position limits, and their
  damping, friction and armature are those of :class:`SimOptions` (the URDF's
  ``<dynamics>`` values are replaced);
- MuJoCo wants principal moments > 0: a body with mass whose smallest principal moment is
  below :data:`MIN_INERTIA` gets it raised to that (the paper's link 2, a thin rod with 0
  about its own axis, and point masses); no joint of the paper's arm turns about those axes,
  and elsewhere the change is 1e-12 kg m^2;
- gravity is the model's (the URDF's root frame; the paper's arm: (0, 0, -g) in the root
  frame, which is +g along z0 of the paper's frame 0).

What the simulated arm has and the model may not know is :class:`SimOptions`: friction, an
extra point mass on a link (by default the child link of the last joint; on the paper's arm
the tip of link 2), a mass scale and the rotor inertia (armature). Integrator: RK4 with a
1 ms step by default.
"""

import math
from typing import Callable, Dict, NamedTuple, Optional, Sequence, Tuple, Union
import xml.etree.ElementTree as ElementTree

import mujoco
import numpy as np

from ..control.pd_feedforward import joint_vector
from ..model.dynamics_model import DynamicsModel, PaperArmModel
from ..model.robot_params import RobotParams
from ..model.urdf_model import RobotDescriptionError, UrdfChainModel
from ..tools.write_urdf import paper_arm_urdf

#: Smallest principal moment of a body with mass [kg m^2] (MuJoCo refuses 0).
MIN_INERTIA = 1e-12
INTEGRATORS = {'RK4': mujoco.mjtIntegrator.mjINT_RK4,
               'implicitfast': mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               'Euler': mujoco.mjtIntegrator.mjINT_EULER}
FRICTION_MODELS = ('mujoco', 'explicit')
#: The paper's joints in its URDF.
JOINT_NAMES = ('joint1', 'joint2')
EXTRA_PAYLOAD_BODY = 'extra_payload'


class SimOptions(NamedTuple):
    """What the simulated arm has that the model may not know; all off by default."""

    # Per joint; () means 0 on every joint.
    viscous_friction: Sequence[float] = ()      # [N m s/rad]
    coulomb_friction: Sequence[float] = ()      # [N m]
    armature: Sequence[float] = ()              # rotor inertia [kg m^2]
    extra_payload_mass: float = 0.0             # [kg], a point mass on payload_link
    # [m], 2 or 3 values in payload_link's frame from the robot's payload origin (the paper's
    # arm: along x2, y2 from the tip of link 2); () means 0.
    extra_payload_offset: Sequence[float] = ()
    payload_link: str = ''                      # '': the robot's default (SimRobot)
    mass_scale: float = 1.0                     # scales the links' masses and inertias
    timestep: float = 1e-3                      # [s]
    integrator: str = 'RK4'
    # 'mujoco': joint damping and frictionloss (MuJoCo's soft constraint); 'explicit':
    # -fv qd - fc sign(qd) from the state at each step, the textbook model identification
    # assumes.
    friction_model: str = 'mujoco'


class SimRobot(NamedTuple):
    """The URDF MuJoCo builds, its simulated joints (in order) and what is welded."""

    urdf_text: str
    joint_names: Tuple[str, ...]
    locked_positions: Dict[str, float]
    gravity: Tuple[float, float, float]
    payload_link: str                       # default link of the extra payload
    payload_origin: Tuple[float, float, float]   # its position there before the offset
    fixed_mass_links: Tuple[str, ...] = ()  # links mass_scale leaves alone
    source: str = 'robot_description'

    @property
    def n(self) -> int:
        return len(self.joint_names)


def paper_robot(params: RobotParams) -> SimRobot:
    """Return the paper's arm: the URDF of write_urdf, gravity (0, 0, -g), payload at the tip."""
    return SimRobot(paper_arm_urdf(params), JOINT_NAMES, {}, (0.0, 0.0, -params.g), 'link2',
                    (params.a2, 0.0, 0.0), ('payload',), 'paper arm')


def _child_links(urdf_text) -> Dict[str, str]:
    root = ElementTree.fromstring(urdf_text)
    return {joint.get('name'): joint.find('child').get('link')
            for joint in root.findall('joint') if joint.find('child') is not None}


def urdf_robot(urdf_text: str, model: Optional[UrdfChainModel] = None,
               source: str = 'robot_description') -> SimRobot:
    """
    Return the URDF arm of ``model`` (default: all its movable non-mimic joints).

    Joints, locked positions and gravity are those of the :class:`UrdfChainModel` (its checks
    and messages); a mimic joint that moves is refused, since it would need a constraint.
    """
    if model is None:
        model = UrdfChainModel.from_urdf_string(urdf_text, source=source)
    moving_mimic = [name for name in model.mimic_joints if name not in model.locked_joints]
    if moving_mimic:
        raise RobotDescriptionError(
            f'{source}: the simulated arm cannot move mimic joints ({", ".join(moving_mimic)}'
            '); lock their masters with joint_names and locked_positions')
    child = _child_links(urdf_text)[model.joint_names[-1]]
    return SimRobot(urdf_text, tuple(model.joint_names), dict(model.locked_joints),
                    tuple(model.gravity), child, (0.0, 0.0, 0.0), (), model.source)


def sim_robot(robot: Union[SimRobot, RobotParams, DynamicsModel],
              urdf_text: Optional[str] = None) -> SimRobot:
    """Return the SimRobot of RobotParams, a PaperArmModel or a UrdfChainModel (+ its text)."""
    if isinstance(robot, SimRobot):
        return robot
    if isinstance(robot, RobotParams):
        return paper_robot(robot)
    if isinstance(robot, PaperArmModel):
        return paper_robot(robot.params)
    if isinstance(robot, UrdfChainModel):
        if urdf_text is None:
            raise ValueError('a URDF arm needs its URDF text to be simulated')
        return urdf_robot(urdf_text, robot, robot.source)
    raise TypeError(f'cannot simulate {type(robot).__name__}')


class _Resolved(NamedTuple):
    viscous: np.ndarray
    coulomb: np.ndarray
    armature: np.ndarray
    offset: np.ndarray


def _check_options(options: SimOptions, n: int) -> _Resolved:
    viscous, coulomb, armature = (np.array(joint_vector(name, getattr(options, name), n, 0.0,
                                                        0.0))
                                  for name in ('viscous_friction', 'coulomb_friction',
                                               'armature'))
    offset = list(options.extra_payload_offset) or [0.0, 0.0, 0.0]
    if len(offset) not in (2, 3) or not all(np.isfinite(offset)):
        raise ValueError(f'extra_payload_offset needs 2 or 3 finite values, got {offset}')
    offset = np.array(list(offset) + [0.0] * (3 - len(offset)), dtype=float)
    if not (np.isfinite(options.extra_payload_mass) and options.extra_payload_mass >= 0.0):
        raise ValueError(f'extra_payload_mass must be >= 0, got {options.extra_payload_mass}')
    if not (np.isfinite(options.mass_scale) and options.mass_scale > 0.0):
        raise ValueError(f'mass_scale must be > 0, got {options.mass_scale}')
    if not (np.isfinite(options.timestep) and 0.0 < options.timestep <= 0.1):
        raise ValueError(f'timestep must be in (0, 0.1] s, got {options.timestep}')
    if options.friction_model not in FRICTION_MODELS:
        raise ValueError(f'friction_model must be one of {FRICTION_MODELS}, got '
                         f'{options.friction_model!r}')
    if options.integrator not in INTEGRATORS:
        raise ValueError(f'integrator must be one of {tuple(INTEGRATORS)}, got '
                         f'{options.integrator!r}')
    return _Resolved(viscous, coulomb, armature, offset)


def mujoco_urdf(urdf_text: str) -> str:
    """Return the URDF without visuals, collisions and mimic tags, with compiler options."""
    root = ElementTree.fromstring(urdf_text)
    for link in root.findall('link'):
        for tag in ('visual', 'collision'):
            for element in link.findall(tag):
                link.remove(element)
    for joint in root.findall('joint'):
        for element in joint.findall('mimic'):
            joint.remove(element)
    for element in root.findall('mujoco'):
        root.remove(element)
    extension = ElementTree.SubElement(root, 'mujoco')
    ElementTree.SubElement(extension, 'compiler', inertiafromgeom='false', fusestatic='false',
                           discardvisual='true', balanceinertia='false', angle='radian')
    return ElementTree.tostring(root, encoding='unicode')


def _raise_small_moments(body):
    """Raise principal moments below MIN_INERTIA of a body with mass (see the module)."""
    full = np.array(body.fullinertia, dtype=float)
    if np.isnan(full[0]):
        body.inertia = np.maximum(np.asarray(body.inertia, dtype=float), MIN_INERTIA)
        return
    matrix = np.array([[full[0], full[3], full[4]], [full[3], full[1], full[5]],
                       [full[4], full[5], full[2]]])
    if not np.any(full[3:]):
        diagonal = np.maximum(full[:3], MIN_INERTIA)
        body.fullinertia = np.concatenate([diagonal, full[3:]])
        return
    moments, axes = np.linalg.eigh(matrix)
    if moments.min() >= MIN_INERTIA:
        return
    fixed = axes @ np.diag(np.maximum(moments, MIN_INERTIA)) @ axes.T
    body.fullinertia = [fixed[0, 0], fixed[1, 1], fixed[2, 2], fixed[0, 1], fixed[0, 2],
                        fixed[1, 2]]


def _weld(spec, joint, value):
    """Remove ``joint`` and fix its body where the joint at ``value`` would hold it."""
    body = joint.parent
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(body.quat, dtype=float))
    rotation = rotation.reshape(3, 3)
    axis = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis)
    centre = np.asarray(joint.pos, dtype=float)
    if joint.type == mujoco.mjtJoint.mjJNT_SLIDE:
        body.pos = np.asarray(body.pos) + rotation @ (axis * value)
    elif joint.type == mujoco.mjtJoint.mjJNT_HINGE:
        turn = np.zeros(4)
        mujoco.mju_axisAngle2Quat(turn, axis, value)
        turn_matrix = np.zeros(9)
        mujoco.mju_quat2Mat(turn_matrix, turn)
        body.pos = np.asarray(body.pos) + rotation @ (centre - turn_matrix.reshape(3, 3)
                                                      @ centre)
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, np.asarray(body.quat, dtype=float), turn)
        body.quat = quat
    else:
        raise ValueError(f'cannot lock joint {joint.name!r} of MuJoCo type {joint.type}')
    spec.delete(joint)


def mujoco_spec(robot, options: SimOptions = SimOptions()) -> mujoco.MjSpec:
    """Return the MjSpec of ``robot`` (SimRobot or RobotParams) with ``options``."""
    robot = sim_robot(robot)
    resolved = _check_options(options, robot.n)
    try:
        spec = mujoco.MjSpec.from_string(mujoco_urdf(robot.urdf_text))
    except (ValueError, ElementTree.ParseError) as exc:
        raise ValueError(f'{robot.source}: MuJoCo cannot read the URDF: {exc}') from None
    spec.option.timestep = float(options.timestep)
    spec.option.integrator = INTEGRATORS[options.integrator]
    spec.option.gravity = np.asarray(robot.gravity, dtype=float)
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    scale = float(options.mass_scale)
    for body in spec.bodies[1:]:
        if scale != 1.0 and body.name not in robot.fixed_mass_links:
            body.mass = scale * body.mass
            if not np.isnan(body.fullinertia[0]):
                body.fullinertia = scale * np.asarray(body.fullinertia)
            else:
                body.inertia = scale * np.asarray(body.inertia)
        if body.mass > 0.0:
            _raise_small_moments(body)
    joints = {joint.name: joint for joint in spec.joints}
    missing = [name for name in robot.joint_names + tuple(robot.locked_positions)
               if name not in joints]
    if missing:
        raise ValueError(f'{robot.source}: MuJoCo found no joint {missing} in the URDF')
    for name, value in robot.locked_positions.items():
        _weld(spec, joints[name], value)
    in_mujoco = options.friction_model == 'mujoco'
    for k, name in enumerate(robot.joint_names):
        joint = joints[name]
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.stiffness = np.zeros(3)
        joint.damping = [float(resolved.viscous[k]) if in_mujoco else 0.0, 0.0, 0.0]
        joint.frictionloss = float(resolved.coulomb[k]) if in_mujoco else 0.0
        joint.armature = float(resolved.armature[k])
    if options.extra_payload_mass > 0.0:
        link = options.payload_link or robot.payload_link
        body = spec.body(link)
        if body is None:
            raise ValueError(f'{robot.source}: payload_link {link!r} is not a link of the URDF')
        origin = np.asarray(robot.payload_origin if link == robot.payload_link
                            else (0.0, 0.0, 0.0))
        body.add_body(name=EXTRA_PAYLOAD_BODY, pos=origin + resolved.offset,
                      mass=float(options.extra_payload_mass), explicitinertial=True,
                      inertia=[MIN_INERTIA] * 3, ipos=[0.0, 0.0, 0.0])
    return spec


def build_model(robot, options: SimOptions = SimOptions()) -> mujoco.MjModel:
    """Compile the MjModel of ``robot`` (SimRobot or RobotParams) with ``options``."""
    spec = mujoco_spec(robot, options)
    try:
        return spec.compile()
    except ValueError as exc:
        raise ValueError(f'{sim_robot(robot).source}: MuJoCo cannot compile the arm: '
                         f'{" ".join(str(exc).split())}') from None


def joint_addresses(model: mujoco.MjModel, names) -> Tuple[np.ndarray, np.ndarray]:
    """Return the qpos and dof addresses of the joints ``names``."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in names]
    if min(ids) < 0:
        raise ValueError(f'MuJoCo has no joint {[n for n, i in zip(names, ids) if i < 0]}')
    return (np.array([model.jnt_qposadr[i] for i in ids]),
            np.array([model.jnt_dofadr[i] for i in ids]))


def inverse_dynamics(model: mujoco.MjModel, q, qd, qdd, data=None,
                     joint_names=None) -> np.ndarray:
    """
    Joint torques for each state by MuJoCo's ``mj_inverse``; the shape of ``q`` (..., n).

    ``joint_names``: the joints of the last axis (default: all of the model's, in order).
    """
    q = np.asarray(q, dtype=float)
    qd = np.broadcast_to(np.asarray(qd, dtype=float), q.shape)
    qdd = np.broadcast_to(np.asarray(qdd, dtype=float), q.shape)
    data = mujoco.MjData(model) if data is None else data
    if joint_names is None:
        qpos, dofs = np.arange(model.nq), np.arange(model.nv)
    else:
        qpos, dofs = joint_addresses(model, joint_names)
    n = len(dofs)
    out = np.empty_like(q)
    flat_q, flat_qd, flat_qdd = (a.reshape(-1, n) for a in (q, qd, qdd))
    flat_out = out.reshape(-1, n)
    for k in range(flat_q.shape[0]):
        data.qpos[qpos] = flat_q[k]
        data.qvel[dofs] = flat_qd[k]
        data.qacc[dofs] = flat_qdd[k]
        mujoco.mj_inverse(model, data)
        flat_out[k] = data.qfrc_inverse[dofs]
    return out


class SimArm:
    """A stepping MuJoCo arm: hold an effort for one step, read position and velocity."""

    def __init__(self, robot, options: SimOptions = SimOptions(), q0=None, qd0=None,
                 noise_std=(0.0, 0.0), seed=0, urdf_text=None):
        """
        Build the arm of ``robot`` (RobotParams, SimRobot, or a DynamicsModel).

        A UrdfChainModel needs ``urdf_text``. ``q0``, ``qd0``: n values (default 0);
        ``noise_std``: the standard deviations of the measured position and velocity.
        """
        self.robot = sim_robot(robot, urdf_text)
        self.options = options
        resolved = _check_options(options, self.robot.n)
        self.model = build_model(self.robot, options)
        self.data = mujoco.MjData(self.model)
        self._qpos, self._dofs = joint_addresses(self.model, self.robot.joint_names)
        self._viscous, self._coulomb = resolved.viscous, resolved.coulomb
        self.data.qpos[self._qpos] = joint_vector('q0', q0, self.robot.n, default=0.0)
        self.data.qvel[self._dofs] = joint_vector('qd0', qd0, self.robot.n, default=0.0)
        mujoco.mj_forward(self.model, self.data)
        self.steps = 0
        self.noise_std = tuple(float(v) for v in noise_std)
        if len(self.noise_std) != 2 or not all(math.isfinite(v) and v >= 0.0
                                               for v in self.noise_std):
            raise ValueError(f'noise_std needs two finite values >= 0 (position, velocity), '
                             f'got {list(noise_std)}')
        self._rng = np.random.default_rng(seed)

    @property
    def n(self) -> int:
        return self.robot.n

    @property
    def joint_names(self) -> Tuple[str, ...]:
        return self.robot.joint_names

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Return the simulated time [s]: steps x timestep (not MuJoCo's accumulated sum)."""
        return self.steps * self.timestep

    def state(self):
        """Return the true position [rad] and velocity [rad/s] of the joints (copies)."""
        return self.data.qpos[self._qpos], self.data.qvel[self._dofs]

    def measure(self):
        """Return position and velocity with the configured Gaussian noise."""
        q, qd = self.state()
        if self.noise_std[0] > 0.0:
            q = q + self._rng.normal(0.0, self.noise_std[0], self.n)
        if self.noise_std[1] > 0.0:
            qd = qd + self._rng.normal(0.0, self.noise_std[1], self.n)
        return q, qd

    def energy(self) -> float:
        """Return the kinetic plus potential energy [J] of the arm (MuJoCo's, payload included)."""
        model, data = self.model, self.data
        enabled = model.opt.enableflags
        model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        mujoco.mj_energyPos(model, data)
        mujoco.mj_energyVel(model, data)
        model.opt.enableflags = enabled
        return float(data.energy[0] + data.energy[1])

    def step(self, effort):
        """Apply ``effort`` [N m or N] at the joints (n values) for one step."""
        effort = np.asarray(effort, dtype=float)
        if self.options.friction_model == 'explicit':
            qd = self.data.qvel[self._dofs]
            effort = effort - self._viscous * qd - self._coulomb * np.sign(qd)
        self.data.qfrc_applied[self._dofs] = effort
        mujoco.mj_step(self.model, self.data)
        self.steps += 1


class SimResult(NamedTuple):
    """Time [s], desired and actual q, qd, applied effort, feedforward used; (steps+1, n)."""

    t: np.ndarray
    q_des: np.ndarray
    qd_des: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    feedforward: np.ndarray


def simulate(arm: SimArm, duration: float,
             control: Callable[[float, np.ndarray, np.ndarray], tuple],
             reference: Callable[[float], tuple],
             hold: float = 0.0) -> SimResult:
    """
    Run ``arm`` for ``duration + hold`` s; at every step ``control(t, q, qd)`` gives the effort.

    ``control`` returns ``(effort, feedforward_used)``; ``reference(t)`` returns the desired
    ``(q, qd)`` that is logged beside the state. The effort is held over each step (zero-order
    hold, as a controller sampling at the step rate would apply it).
    """
    n = int(round((duration + hold) / arm.timestep))
    t = np.arange(n + 1) * arm.timestep
    shape = (n + 1, arm.n)
    q_des, qd_des, q_log, qd_log, effort_log, ff_log = (np.zeros(shape) for _ in range(6))
    for k in range(n + 1):
        q_true, qd_true = arm.state()
        q_meas, qd_meas = arm.measure()
        effort, feedforward = control(t[k], q_meas, qd_meas)
        q_des[k], qd_des[k] = reference(t[k])
        q_log[k], qd_log[k] = q_true, qd_true
        effort_log[k], ff_log[k] = effort, feedforward
        if k < n:
            arm.step(effort)
    return SimResult(t, q_des, qd_des, q_log, qd_log, effort_log, ff_log)
