"""
Test helper: a 6-joint arm with generic inertials, and its simulated (MuJoCo) recordings.

The arm is example-robot-data's UR5 with every moving link's inertial made generic (mass,
centre of mass off the axes, a full rotational inertia, all physically valid), so that no
base parameter is zero by symmetry.  The simulated arm (twolink_dynamics.sim, MuJoCo reading
the URDF) adds explicit viscous and Coulomb friction and a point payload on the last link,
and tracks an excitation trajectory with PD + the nominal feedforward.
"""

from typing import NamedTuple
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin

from twolink_dynamics.analysis.excitation import motion_limits, optimise_excitation
from twolink_dynamics.analysis.urdf_identification import base_parameter_set
from twolink_dynamics.model.motion import Motion
from twolink_dynamics.model.urdf_model import UrdfChainModel
from twolink_dynamics.sim.closed_loop import run_motion
from twolink_dynamics.sim.mujoco_model import SimArm, SimOptions
from urdf_references import robot_path

VISCOUS = (0.8, 1.0, 0.6, 0.3, 0.25, 0.2)
COULOMB = (1.5, 2.0, 1.2, 0.5, 0.4, 0.3)
PAYLOAD_MASS = 1.0
PAYLOAD_OFFSET = (0.03, -0.02, 0.05)
PAYLOAD_LINK = 'wrist_3_link'
#: [rad/s]: tanh(qd / this) for sign(qd); larger than fc dt / I of the wrist (stable steps).
FRICTION_SMOOTHING = 0.02
#: The fit leaves out samples slower than this [rad/s]: tanh(7.5) = 1 - 6e-7.
MIN_SPEED = 0.15


def generic_arm_text(seed=3) -> str:
    """Return the UR5 URDF with generic inertials on every link that has mass."""
    with open(robot_path('ur_description/urdf/ur5_robot.urdf'), encoding='utf-8') as stream:
        root = ElementTree.fromstring(stream.read())
    rng = np.random.default_rng(seed)
    for link in root.findall('link'):
        inertial = link.find('inertial')
        if inertial is None or float(inertial.find('mass').get('value')) <= 0.0:
            continue
        mass = float(inertial.find('mass').get('value')) * rng.uniform(0.8, 1.2)
        origin = inertial.find('origin')
        xyz = np.array([float(v) for v in origin.get('xyz', '0 0 0').split()])
        origin.set('xyz', ' '.join(f'{v:.6f}' for v in xyz + rng.uniform(-0.03, 0.03, 3)))
        origin.set('rpy', '0 0 0')
        inertial.find('mass').set('value', f'{mass:.6f}')
        sides = rng.uniform(0.05, 0.25, 3)            # a box: moments satisfy the triangle
        moments = mass / 12.0 * (np.sum(sides ** 2) - sides ** 2)
        rotation = pin.utils.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
        tensor = rotation @ np.diag(moments) @ rotation.T
        inertia = inertial.find('inertia')
        for key, (i, j) in {'ixx': (0, 0), 'ixy': (0, 1), 'ixz': (0, 2), 'iyy': (1, 1),
                            'iyz': (1, 2), 'izz': (2, 2)}.items():
            inertia.set(key, f'{tensor[i, j]:.8f}')
    return ElementTree.tostring(root, encoding='unicode')


def true_parameters(model, base):
    """Return the standard parameters of the simulated arm: the model plus the payload."""
    theta = base.theta_nominal.copy()
    body = base.links.index(PAYLOAD_LINK)
    payload = pin.Inertia(PAYLOAD_MASS, np.array(PAYLOAD_OFFSET), np.zeros((3, 3)))
    theta[10 * body:10 * body + 10] += payload.toDynamicParameters()
    return theta


class Recording(NamedTuple):
    """The simulated run at the simulation rate: t, q, qd, effort; the trajectory used."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    condition_number: float


def excitation(model, base, evaluations=0):
    """Return the excitation of the tests: 5 harmonics, 10 s, within half the speed limits."""
    limits = motion_limits(model, q0=[0.0, -1.2, 1.0, -1.2, 0.0, 0.0], max_excursion=1.0,
                           velocity_fraction=0.5)
    return optimise_excitation(model, base, period=10.0, harmonics=5, limits=limits,
                               samples=100, starts=6, evaluations=evaluations)


def simulate_excitation(text, timestep=0.00025, periods=1.0) -> Recording:
    """
    Run the excitation on the simulated arm with friction and payload (MuJoCo, 4 kHz).

    The friction torque is applied here, ``-fv qd - fc tanh(qd / 0.02)``: Coulomb friction
    with a smooth reversal (no chatter of sign(qd) around qd = 0 in the recorded effort); it
    is sign(qd) fc to 1e-6 above 0.15 rad/s, where the fit uses the samples (min_speed).
    """
    model = UrdfChainModel.from_urdf_string(text)
    base = base_parameter_set(model)
    found = excitation(model, base)
    trajectory = found.trajectory
    options = SimOptions(extra_payload_mass=PAYLOAD_MASS, extra_payload_offset=PAYLOAD_OFFSET,
                         payload_link=PAYLOAD_LINK, timestep=timestep)
    arm = SimArm(model, options, q0=trajectory.q0, urdf_text=text)
    inertia = np.diag(model.mass_matrix(trajectory.q0))
    kp, kd = inertia * 30.0 ** 2, 2.0 * inertia * 30.0
    steps = int(round(periods * trajectory.period / timestep))
    t = np.arange(steps + 1) * timestep
    q_ref, qd_ref, qdd_ref = trajectory.evaluate(t)
    feedforward = model.split(q_ref, qd_ref, qdd_ref).total
    q, qd, effort = (np.zeros_like(q_ref) for _ in range(3))
    viscous, coulomb = np.array(VISCOUS), np.array(COULOMB)
    for k in range(steps + 1):
        q[k], qd[k] = arm.state()
        effort[k] = feedforward[k] + kp * (q_ref[k] - q[k]) + kd * (qd_ref[k] - qd[k])
        arm.step(effort[k] - viscous * qd[k] - coulomb * np.tanh(qd[k] / FRICTION_SMOOTHING))
    return Recording(t, q, qd, effort, found.condition_number)


#: The closed-loop comparison: a bang-bang motion of every joint (closed_loop_study's).
CLOSED_LOOP_MOTION = Motion([0.0, -1.2, 1.0, -1.2, 0.0, 0.0], [0.5, -0.7, 1.5, -0.7, 0.5, 0.5],
                            1.5)


def closed_loop_rms(text, nominal, identified, motion=CLOSED_LOOP_MOTION) -> dict:
    """
    Return RMS tracking errors [rad] per joint with the nominal and the identified feedforward.

    The plant is the arm of ``text`` with the payload and friction; the controller is
    closed_loop_study's ``run_motion`` (EffortController), kp = 100 M_ii, kd = 20 M_ii at
    the start.
    """
    inertia = np.diag(nominal.mass_matrix(motion.start))
    kp, kd = tuple(inertia * 100.0), tuple(inertia * 20.0)
    options = SimOptions(extra_payload_mass=PAYLOAD_MASS, extra_payload_offset=PAYLOAD_OFFSET,
                         payload_link=PAYLOAD_LINK, viscous_friction=VISCOUS,
                         coulomb_friction=COULOMB, friction_model='explicit')
    errors = {}
    for name, feedforward in (('nominal', nominal), ('identified', identified)):
        plant = SimArm(nominal, options, q0=motion.start, urdf_text=text)
        errors[name] = run_motion(name, motion, feedforward, plant, kp, kd).rms
    return errors
