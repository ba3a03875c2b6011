"""
The simulated identification experiment: a 6-joint arm, friction, a payload, its recordings.

The arm is example-robot-data's UR5 (or any URDF) with every moving link's inertial made
generic (mass, centre of mass off the axes, a full rotational inertia, all physically valid),
so that no base parameter is zero by symmetry.  The simulated arm (MuJoCo reading the URDF)
adds viscous and Coulomb friction and a point payload on the last link the model does not
know, and tracks an excitation trajectory with PD + the nominal feedforward.  The tests and
``bench/identification_study.py`` (docs/results/identification.md) identify its recordings.
"""

from typing import NamedTuple
import xml.etree.ElementTree as ElementTree

import numpy as np
import pinocchio as pin

from .closed_loop import run_motion
from .mujoco_model import SimArm, SimOptions
from ..analysis.excitation import motion_limits, optimise_excitation
from ..analysis.measured import accelerations, load_joint_states, write_joint_states
from ..analysis.urdf_identification import base_parameter_set, fit_urdf, regressor
from ..config_paths import example_robot_data_dir
from ..model.motion import Motion
from ..model.urdf_model import UrdfChainModel

VISCOUS = (0.8, 1.0, 0.6, 0.3, 0.25, 0.2)
COULOMB = (1.5, 2.0, 1.2, 0.5, 0.4, 0.3)
PAYLOAD_MASS = 1.0
PAYLOAD_OFFSET = (0.03, -0.02, 0.05)
PAYLOAD_LINK = 'wrist_3_link'
#: [rad/s]: tanh(qd / this) for sign(qd); larger than fc dt / I of the wrist (stable steps).
FRICTION_SMOOTHING = 0.02
#: The fit leaves out samples slower than this [rad/s]: tanh(7.5) = 1 - 6e-7.
MIN_SPEED = 0.15
#: A base parameter is significant when its torque is at least this share of the RMS torque
#: of some joint (10 of the 36 on this excitation); smaller ones are judged by the torque.
SIGNIFICANT_SHARE = 0.05


#: The arm's URDF inside example-robot-data's robots folder.
UR5_URDF = 'ur_description/urdf/ur5_robot.urdf'
#: Header stamps of the written recordings start here (an epoch time, as a real arm's).
RECORDING_START_NS = 1_700_000_000 * 1_000_000_000


def ur5_text() -> str:
    """Return example-robot-data's UR5 URDF (FileNotFoundError if it is not installed)."""
    robots = example_robot_data_dir()
    if robots is None:
        raise FileNotFoundError("the experiment arm is example-robot-data's UR5: "
                                'pip install example-robot-data')
    with open(f'{robots}/{UR5_URDF}', encoding='utf-8') as stream:
        return stream.read()


def generic_arm_text(seed=3, urdf_text=None) -> str:
    """Return ``urdf_text`` (default the UR5) with generic inertials on every link with mass."""
    root = ElementTree.fromstring(ur5_text() if urdf_text is None else urdf_text)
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


def torque_shares(model, base, q, qd, qdd, tau) -> np.ndarray:
    """Return per base parameter its true torque's RMS over a joint's RMS torque (largest)."""
    truth = base.combination @ true_parameters(model, base)
    y = regressor(model, q, qd, qdd)[..., base.independent]
    torque = np.sqrt(np.mean(np.asarray(tau) ** 2, axis=0))[:, None]
    return (np.sqrt(np.mean((y * truth) ** 2, axis=0)) / torque).max(axis=0)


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


def simulate_excitation(text, timestep=0.00025, periods=1) -> Recording:
    """
    Run the excitation on the simulated arm with friction and payload (MuJoCo RK4, 4 kHz).

    Viscous friction is MuJoCo's joint damping, evaluated inside the integrator (RK4) like
    the rest of the dynamics. Coulomb friction, ``fc tanh(qd / 0.02)``, is applied with the
    held effort: a smooth reversal (no chatter of sign(qd) around qd = 0), equal to
    sign(qd) fc to 1e-6 above 0.15 rad/s, where the fit uses the samples (min_speed).

    The controller's effort is held over each step, so it jumps at every sample time. The
    effort recorded at t_k is the mean of the effort held just before and just after t_k,
    which is the torque acting at t_k to O(h^2), as a torque sensor sampled at t_k reads it;
    recording the held command itself would lag by half a step. ``periods`` repeats the
    (periodic) excitation.
    """
    model = UrdfChainModel.from_urdf_string(text)
    base = base_parameter_set(model)
    found = excitation(model, base)
    trajectory = found.trajectory
    options = SimOptions(extra_payload_mass=PAYLOAD_MASS, extra_payload_offset=PAYLOAD_OFFSET,
                         payload_link=PAYLOAD_LINK, timestep=timestep, integrator='RK4',
                         viscous_friction=VISCOUS, friction_model='mujoco')
    arm = SimArm(model, options, q0=trajectory.q0, urdf_text=text)
    inertia = np.diag(model.mass_matrix(trajectory.q0))
    kp, kd = inertia * 30.0 ** 2, 2.0 * inertia * 30.0
    steps = int(round(periods * trajectory.period / timestep))
    t = np.arange(steps + 1) * timestep
    q_ref, qd_ref, qdd_ref = trajectory.evaluate(t)
    feedforward = model.split(q_ref, qd_ref, qdd_ref).total
    q, qd, held = (np.zeros_like(q_ref) for _ in range(3))
    coulomb = np.array(COULOMB)
    for k in range(steps + 1):
        q[k], qd[k] = arm.state()
        held[k] = feedforward[k] + kp * (q_ref[k] - q[k]) + kd * (qd_ref[k] - qd[k])
        arm.step(held[k] - coulomb * np.tanh(qd[k] / FRICTION_SMOOTHING))
    effort = held.copy()
    effort[1:] = 0.5 * (held[:-1] + held[1:])
    return Recording(t, q, qd, effort, found.condition_number)


def one_period(recording: Recording) -> Recording:
    """Return the first 10 s of ``recording`` (one period of the excitation)."""
    end = int(np.searchsorted(recording.t, 10.0, side='right'))
    return recording._replace(t=recording.t[:end], q=recording.q[:end],
                              qd=recording.qd[:end], effort=recording.effort[:end])


def messy_bag(path, recording, model, rng):
    """Write a 1 kHz recording as a real driver might: jitter, drops, extra joints, no qd."""
    index = np.arange(0, len(recording.t), 4)
    index = index + rng.integers(-1, 2, len(index))             # +-0.25 ms stamp jitter
    index = np.clip(index, 0, len(recording.t) - 1)
    index = np.unique(index[rng.random(len(index)) > 0.03])     # 3 % dropped
    names = list(model.joint_names) + ['gripper_joint']
    order = rng.permutation(len(names))
    values = [np.column_stack([x, np.zeros(len(x))])[:, order]
              for x in (recording.q[index], recording.qd[index], recording.effort[index])]
    write_joint_states(path, recording.t[index], *values, names=[names[i] for i in order],
                       fields=('position', 'effort'), start_ns=RECORDING_START_NS)


#: Sensor noise of the noisy recording (standard deviations): position [rad] (an encoder's),
#: velocity [rad/s], effort [N m].
SENSOR_NOISE = (1e-5, 0.002, 0.02)


class RecordingFit(NamedTuple):
    """The fit of a recording, the samples it used and each parameter's torque share."""

    result: object              # UrdfFit
    relative_errors: np.ndarray  # per base parameter, against the simulated arm's
    shares: np.ndarray          # per base parameter (torque_shares)


def identify_recording(bag, model, base, recording, noise=None, window=41, seed=11):
    """
    Write ``recording`` at 1 kHz as /joint_states to ``bag``, read it back and fit it.

    ``noise``: standard deviations of position, velocity and effort (None: none). The
    accelerations are the Savitzky-Golay derivative (order 3) of the recorded velocity over
    ``window`` samples; the filter's edges are left out.
    """
    every = slice(None, None, 4)
    values = [recording.q[every], recording.qd[every], recording.effort[every]]
    if noise is not None:
        rng = np.random.default_rng(seed)
        values = [x + rng.normal(0.0, sigma, x.shape) for x, sigma in zip(values, noise)]
    write_joint_states(bag, recording.t[every], *values, names=model.joint_names,
                       start_ns=RECORDING_START_NS)
    data = load_joint_states(bag, joint_names=model.joint_names)
    qd, qdd = accelerations(data, 'savgol', window, 3)
    inner = slice(window // 2, -(window // 2))
    q, qd, qdd, tau = data.q[inner], qd[inner], qdd[inner], data.effort[inner]
    result = fit_urdf(model, base, q, qd, qdd, tau, min_speed=MIN_SPEED)
    truth = base.combination @ true_parameters(model, base)
    return RecordingFit(result, np.abs(result.base_vector() / truth - 1.0),
                        torque_shares(model, base, q, qd, qdd, tau))


#: The closed-loop comparison: a bang-bang motion of every joint (closed_loop_study's).
CLOSED_LOOP_MOTION = Motion([0.0, -1.2, 1.0, -1.2, 0.0, 0.0], [0.5, -0.7, 1.5, -0.7, 0.5, 0.5],
                            1.5)


def closed_loop_rms(text, nominal, identified, motion=CLOSED_LOOP_MOTION) -> dict:
    """Return RMS tracking errors [rad] per joint: {'nominal': ..., 'identified': ...}."""
    runs = closed_loop_runs(text, nominal, identified, motion)
    return {name: run.rms for name, run in runs.items()}


def closed_loop_runs(text, nominal, identified, motion=CLOSED_LOOP_MOTION) -> dict:
    """
    Return the closed-loop runs (CaseResult) with the nominal and the identified feedforward.

    The plant is the arm of ``text`` with the payload and friction; the controller is
    closed_loop_study's ``run_motion`` (EffortController), kp = 100 M_ii, kd = 20 M_ii at
    the start.
    """
    inertia = np.diag(nominal.mass_matrix(motion.start))
    kp, kd = tuple(inertia * 100.0), tuple(inertia * 20.0)
    options = SimOptions(extra_payload_mass=PAYLOAD_MASS, extra_payload_offset=PAYLOAD_OFFSET,
                         payload_link=PAYLOAD_LINK, viscous_friction=VISCOUS,
                         coulomb_friction=COULOMB, friction_model='explicit')
    runs = {}
    for name, feedforward in (('nominal', nominal), ('identified', identified)):
        plant = SimArm(nominal, options, q0=motion.start, urdf_text=text)
        runs[name] = run_motion(name, motion, feedforward, plant, kp, kd)
    return runs
