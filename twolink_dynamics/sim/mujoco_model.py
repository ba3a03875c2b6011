"""
A MuJoCo model of the paper's arm, generated from RobotParams, and an offline simulation loop.

No ROS here. The MJCF uses the paper's frames: the world frame is frame 0 (z0 points down and
gravity is (0, 0, +g)), joint 1 turns about z0, frame 1 sits at (0, 0, d1) with the rotation
of A01(q1 = 0), joint 2 turns about z1 and link 2 lies along x of the joint-2 frame.

- Link 1: mass m1, centre of mass on the joint-1 axis at (0, 0, d1/2), moment ``i1`` about
  z0 and ``i1/2 + m1 d1^2/12`` about the two other axes (a valid body; joint 1 only sees i1).
- Link 2: a uniform thin rod, mass m2, centre of mass a2/2 from joint 2, moment m2 a2^2/12
  about the two perpendicular axes and :data:`ROD_AXIAL_INERTIA` along the rod (MuJoCo wants
  positive principal moments; no joint turns about the rod axis, so the joints never see it).
- The payload of RobotParams (known to the model) and an optional extra payload (unknown to
  the model, :class:`SimOptions`) are point masses at the tip of link 2 plus their offsets.

Integrator: RK4 with a 1 ms step. With the exact model and no friction the feedforward alone
then follows the paper's motions to well under a degree wherever the motion is stable.
"""

from typing import Callable, NamedTuple, Sequence

import mujoco
import numpy as np

from ..model.robot_params import RobotParams

#: Principal moment of link 2 about its own axis [kg m^2]; no joint turns about it.
ROD_AXIAL_INERTIA = 1e-12
#: Principal moments of a point mass [kg m^2]: MuJoCo needs them > 0, no joint sees them.
POINT_INERTIA = 1e-12
INTEGRATORS = ('RK4', 'implicitfast', 'Euler')
FRICTION_MODELS = ('mujoco', 'explicit')
JOINT_NAMES = ('joint1', 'joint2')


class SimOptions(NamedTuple):
    """What the simulated arm has that the model may not know; all off by default."""

    viscous_friction: Sequence[float] = (0.0, 0.0)     # [N m s/rad] per joint
    coulomb_friction: Sequence[float] = (0.0, 0.0)     # [N m] per joint
    extra_payload_mass: float = 0.0                     # [kg] at the tip of link 2
    extra_payload_offset: Sequence[float] = (0.0, 0.0)  # [m] along x2, y2 from the tip
    mass_scale: float = 1.0                             # scales m1, m2 and link inertias
    timestep: float = 1e-3                              # [s]
    integrator: str = 'RK4'
    # 'mujoco': joint damping and frictionloss (MuJoCo's soft constraint); 'explicit':
    # -fv qd - fc sign(qd) from the state at each step, the textbook model identification
    # assumes.
    friction_model: str = 'mujoco'


def _check_options(options: SimOptions):
    for name in ('viscous_friction', 'coulomb_friction', 'extra_payload_offset'):
        value = list(getattr(options, name))
        if len(value) != 2 or not all(np.isfinite(value)):
            raise ValueError(f'{name} needs two finite values, got {value}')
    for name in ('viscous_friction', 'coulomb_friction'):
        if min(getattr(options, name)) < 0.0:
            raise ValueError(f'{name} must be >= 0, got {list(getattr(options, name))}')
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
        raise ValueError(f'integrator must be one of {INTEGRATORS}, got {options.integrator!r}')


def _f(value: float) -> str:
    return repr(float(value))


def _vec(*values) -> str:
    return ' '.join(_f(v) for v in values)


def _point_mass(name, mass, x, y):
    return (f'<body name="{name}" pos="{_vec(x, y, 0.0)}">'
            f'<inertial pos="0 0 0" mass="{_f(mass)}" diaginertia="'
            f'{_vec(POINT_INERTIA, POINT_INERTIA, POINT_INERTIA)}"/>'
            f'<geom type="sphere" size="0.03" contype="0" conaffinity="0"/></body>')


def mjcf(params: RobotParams, options: SimOptions = SimOptions()) -> str:
    """Return the MJCF text of the arm ``params`` with the simulation ``options``."""
    _check_options(options)
    scale = float(options.mass_scale)
    m1, m2, d1, a2 = scale * params.m1, scale * params.m2, params.d1, params.a2
    i1 = scale * params.i1
    i1_perp = i1 / 2.0 + m1 * d1 ** 2 / 12.0
    i2_perp = m2 * a2 ** 2 / 12.0
    payloads = ''
    if params.payload_mass > 0.0:
        payloads += _point_mass('payload', params.payload_mass,
                                a2 + params.payload_offset_x, params.payload_offset_y)
    if options.extra_payload_mass > 0.0:
        payloads += _point_mass('extra_payload', options.extra_payload_mass,
                                a2 + options.extra_payload_offset[0],
                                options.extra_payload_offset[1])
    in_mujoco = options.friction_model == 'mujoco'
    joints = []
    for k in range(2):
        joints.append(
            f'name="{JOINT_NAMES[k]}" type="hinge" axis="0 0 1" '
            f'damping="{_f(options.viscous_friction[k] if in_mujoco else 0.0)}" '
            f'frictionloss="{_f(options.coulomb_friction[k] if in_mujoco else 0.0)}"')
    return f"""<mujoco model="twolink_jaeri_m_89_219">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{_f(options.timestep)}" integrator="{options.integrator}"
          gravity="{_vec(0.0, 0.0, params.g)}">
    <flag contact="disable"/>
  </option>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint {joints[0]}/>
      <inertial pos="{_vec(0.0, 0.0, d1 / 2.0)}" mass="{_f(m1)}"
                diaginertia="{_vec(i1_perp, i1_perp, i1)}"/>
      <geom type="capsule" fromto="{_vec(0, 0, 0, 0, 0, d1)}" size="0.02"
            contype="0" conaffinity="0"/>
      <body name="link2" pos="{_vec(0.0, 0.0, d1)}" xyaxes="1 0 0 0 0 -1">
        <joint {joints[1]}/>
        <inertial pos="{_vec(a2 / 2.0, 0.0, 0.0)}" mass="{_f(m2)}"
                  diaginertia="{_vec(ROD_AXIAL_INERTIA, i2_perp, i2_perp)}"/>
        <geom type="capsule" fromto="{_vec(0, 0, 0, a2, 0, 0)}" size="0.02"
              contype="0" conaffinity="0"/>
        {payloads}
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def build_model(params: RobotParams, options: SimOptions = SimOptions()) -> mujoco.MjModel:
    """Compile the MJCF of :func:`mjcf` into an MjModel."""
    return mujoco.MjModel.from_xml_string(mjcf(params, options))


def inverse_dynamics(model: mujoco.MjModel, q, qd, qdd, data=None) -> np.ndarray:
    """Joint torques [N m] for each state, by MuJoCo's ``mj_inverse``; shape of ``q``."""
    q = np.asarray(q, dtype=float)
    qd = np.broadcast_to(np.asarray(qd, dtype=float), q.shape)
    qdd = np.broadcast_to(np.asarray(qdd, dtype=float), q.shape)
    data = mujoco.MjData(model) if data is None else data
    out = np.empty_like(q)
    flat_q, flat_qd, flat_qdd = (a.reshape(-1, 2) for a in (q, qd, qdd))
    flat_out = out.reshape(-1, 2)
    for k in range(flat_q.shape[0]):
        data.qpos[:] = flat_q[k]
        data.qvel[:] = flat_qd[k]
        data.qacc[:] = flat_qdd[k]
        mujoco.mj_inverse(model, data)
        flat_out[k] = data.qfrc_inverse
    return out


class SimArm:
    """A stepping MuJoCo arm: hold an effort for one step, read position and velocity."""

    def __init__(self, params: RobotParams, options: SimOptions = SimOptions(),
                 q0=(0.0, 0.0), qd0=(0.0, 0.0), noise_std=(0.0, 0.0), seed=0):
        self.options = options
        self.model = build_model(params, options)
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = q0
        self.data.qvel[:] = qd0
        mujoco.mj_forward(self.model, self.data)
        self.steps = 0
        self.noise_std = tuple(float(v) for v in noise_std)
        self._rng = np.random.default_rng(seed)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Return the simulated time [s]: steps x timestep (not MuJoCo's accumulated sum)."""
        return self.steps * self.timestep

    def state(self):
        """Return the true position [rad] and velocity [rad/s] (copies)."""
        return self.data.qpos.copy(), self.data.qvel.copy()

    def measure(self):
        """Return position and velocity with the configured Gaussian noise."""
        q, qd = self.state()
        if self.noise_std[0] > 0.0:
            q = q + self._rng.normal(0.0, self.noise_std[0], 2)
        if self.noise_std[1] > 0.0:
            qd = qd + self._rng.normal(0.0, self.noise_std[1], 2)
        return q, qd

    def step(self, effort):
        """Apply ``effort`` [N m] at the joints for one step."""
        effort = np.asarray(effort, dtype=float)
        if self.options.friction_model == 'explicit':
            qd = self.data.qvel
            effort = (effort - np.asarray(self.options.viscous_friction) * qd
                      - np.asarray(self.options.coulomb_friction) * np.sign(qd))
        self.data.qfrc_applied[:] = effort
        mujoco.mj_step(self.model, self.data)
        self.steps += 1


class SimResult(NamedTuple):
    """Time [s], desired and actual q, qd, applied effort, feedforward used; (steps+1, 2)."""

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
    shape = (n + 1, 2)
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
