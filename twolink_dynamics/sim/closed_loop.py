"""
Open-loop and closed-loop studies of the feedforward on the simulated (MuJoCo) arm.

Offline, without ROS, with the controller code of the effort_controller node
(:class:`twolink_dynamics.control.pd_feedforward.EffortController`):

- open loop: the feedforward alone (kp = kd = 0) on the exact model without friction;
- closed loop: PD with feedforward against PD alone, on an arm with viscous and Coulomb
  friction and an extra payload (20 % of m2 at the tip by default) the model does not know;
- URDF arms (:func:`urdf_study`): a bang-bang motion of every joint, the feedforward of
  :class:`UrdfChainModel` of that URDF, and the simulated arm (MuJoCo, from the same URDF)
  with friction and a payload the model does not know.

The tables are Markdown lines; ``closed_loop_study`` prints and writes them, and runs the
same arms through the ROS graph (:mod:`twolink_dynamics.tools.closed_loop_ros`).
"""

import math
from typing import NamedTuple

import numpy as np

from .mujoco_model import SimArm, SimOptions, simulate
from ..control.pd_feedforward import EffortController, joint_vector
from ..model.dynamics_model import DynamicsModel, PaperArmModel
from ..model.motion import Motion
from ..model.paper_cases import PAPER_CASES
from ..model.robot_params import RobotParams
from ..model.urdf_model import UrdfChainModel

#: Gains of the closed-loop study, per joint: kp [N m/rad], kd [N m s/rad].
DEFAULT_KP = (100.0, 100.0)
DEFAULT_KD = (10.0, 10.0)
#: Friction of the closed-loop study's arm, per joint (unknown to the model).
DEFAULT_VISCOUS = (0.1, 0.1)
DEFAULT_COULOMB = (0.1, 0.1)
#: Unknown payload of the closed-loop study, as a fraction of m2, at the tip.
DEFAULT_PAYLOAD_FRACTION = 0.2
#: URDF arms: the gains' bandwidth [rad/s], the motion's duration [s], the payload [kg].
DEFAULT_BANDWIDTH = 20.0
DEFAULT_DURATION = 2.0
DEFAULT_URDF_PAYLOAD = 1.0


class CaseResult(NamedTuple):
    """Tracking errors [rad] of one simulated case, per joint."""

    case: str
    final: np.ndarray
    peak: np.ndarray
    rms: np.ndarray
    run: object


class UrdfStudy(NamedTuple):
    """A URDF arm, one motion, the gains, and what the simulated arm has that the model lacks."""

    path: str
    text: str
    model: UrdfChainModel      # what the feedforward computes (no unknown payload)
    motion: Motion
    kp: tuple
    kd: tuple
    options: SimOptions        # friction and the unknown payload


def motion_reference(motion: Motion):
    """Return ``reference(t) -> (q, qd, qdd)`` of a motion (bang-bang or a PlayedExcitation)."""
    def reference(t):
        q, qd, qdd = motion.evaluate([t])
        return q[0], qd[0], qdd[0]
    return reference


def case_motion(case) -> Motion:
    """Return the motion of a paper case."""
    paper = PAPER_CASES[case]
    return Motion(list(paper.start_positions), list(paper.goal_positions), paper.duration)


def reference_for(case):
    """Return ``reference(t) -> (q, qd, qdd)`` of a paper case's bang-bang motion."""
    return motion_reference(case_motion(case))


def run_motion(name, motion: Motion, model: DynamicsModel, arm: SimArm, kp, kd,
               use_feedforward=True, setpoint_rate=None, hold=0.0) -> CaseResult:
    """
    Simulate ``motion`` with :class:`EffortController`; return its tracking errors.

    Setpoints and the feedforward (TOTAL of ``model``, from the exact bang-bang
    accelerations) reach the controller stamped like the samples of trajectory_node at
    ``setpoint_rate`` (default: the simulation rate); errors are over the whole run.
    """
    reference = motion_reference(motion)
    events = []
    controller = EffortController(kp, kd, use_feedforward, max_age=1.0,
                                  on_event=lambda state, text: events.append(state),
                                  n=model.n)
    step_ns = int(round(arm.timestep * 1e9))
    rate = setpoint_rate or 1.0 / arm.timestep
    period_ns = int(round(1e9 / rate))
    last_ns = [-1]

    def control(t, q, qd):
        now_ns = int(round(t * 1e9 / step_ns)) * step_ns
        due_ns = now_ns // period_ns * period_ns
        if due_ns > last_ns[0]:
            q_des, qd_des, qdd_des = reference(due_ns * 1e-9)
            controller.add_setpoint(due_ns, q_des, qd_des)
            controller.add_feedforward(due_ns, model.split_one(q_des, qd_des, qdd_des)[-1])
            last_ns[0] = due_ns
        command = controller.update(now_ns, q, qd)
        return command.effort, command.feedforward

    run = simulate(arm, motion.duration, control, lambda t: reference(t)[:2], hold=hold)
    if set(events) != {'tracking'}:
        raise RuntimeError(f'{name}: the controller left tracking: {events}')
    error = run.q - run.q_des
    return CaseResult(name, np.abs(error[-1]), np.abs(error).max(axis=0),
                      np.sqrt(np.mean(error ** 2, axis=0)), run)


def run_case(case, model_params: RobotParams, arm: SimArm, kp, kd, use_feedforward=True,
             setpoint_rate=None, hold=0.0) -> CaseResult:
    """Simulate one paper case with the closed form of ``model_params`` as feedforward."""
    return run_motion(case, case_motion(case), PaperArmModel(model_params), arm, kp, kd,
                      use_feedforward, setpoint_rate, hold)


def open_loop(case, params: RobotParams, timestep=1e-3, integrator='RK4') -> CaseResult:
    """Feedforward alone on the exact model, no friction."""
    paper = PAPER_CASES[case]
    arm = SimArm(params, SimOptions(timestep=timestep, integrator=integrator),
                 q0=paper.start_positions)
    return run_case(case, params, arm, (0.0, 0.0), (0.0, 0.0), True)


def study_options(params: RobotParams, viscous=DEFAULT_VISCOUS, coulomb=DEFAULT_COULOMB,
                  payload_fraction=DEFAULT_PAYLOAD_FRACTION, timestep=1e-3) -> SimOptions:
    """Return the options of the closed-loop study: friction and an unknown tip payload."""
    return SimOptions(viscous_friction=tuple(viscous), coulomb_friction=tuple(coulomb),
                      extra_payload_mass=payload_fraction * params.m2, timestep=timestep)


def closed_loop(case, params: RobotParams, options: SimOptions, kp=DEFAULT_KP, kd=DEFAULT_KD,
                use_feedforward=True) -> CaseResult:
    """PD (with or without feedforward) on an arm with ``options`` the model does not know."""
    arm = SimArm(params, options, q0=PAPER_CASES[case].start_positions)
    return run_case(case, params, arm, kp, kd, use_feedforward)


# URDF arms ----------------------------------------------------------------------------------
def per_joint(name, values, n, low=-math.inf) -> tuple:
    """Return one value per joint from one value (every joint) or n values."""
    values = list(values)
    return joint_vector(name, values * n if len(values) == 1 else values, n, low)


def default_gains(model: DynamicsModel, q, bandwidth=DEFAULT_BANDWIDTH):
    """
    Return kp, kd per joint: critically damped at ``bandwidth`` [rad/s] on M_ii(q).

    ``kp_i = M_ii w^2``, ``kd_i = 2 M_ii w``, each joint as if it moved alone with the inertia
    it sees at ``q`` (the paper's 100 and 10 are w = 17 rad/s, damping 0.87 on joint 2).
    """
    inertia = np.diag(model.mass_matrix(q))
    return tuple(inertia * bandwidth ** 2), tuple(2.0 * inertia * bandwidth)


def urdf_study(path, joint_names=None, start=None, goal=None, duration=DEFAULT_DURATION,
               kp=None, kd=None, viscous=DEFAULT_VISCOUS[:1], coulomb=DEFAULT_COULOMB[:1],
               payload_mass=DEFAULT_URDF_PAYLOAD, payload_link='', payload_offset=(),
               timestep=1e-3, bandwidth=DEFAULT_BANDWIDTH) -> UrdfStudy:
    """
    Return the study of the URDF at ``path``; RobotDescriptionError or ValueError if bad.

    Defaults: every joint from 0 to +0.5 rad (-0.5 where the upper limit is closer) in
    ``duration`` s, the gains of :func:`default_gains` at the start, 1 kg unknown payload on
    the child link of the last joint, the friction of the paper's study on every joint.
    """
    model = UrdfChainModel.from_urdf_file(path, joint_names)
    with open(path, 'r', encoding='utf-8') as stream:
        text = stream.read()
    n = model.n
    start = per_joint('start', [0.0] if start is None else start, n)
    if goal is None:
        upper = [limits[1] for limits in model.position_limits]
        goal = tuple(q + (0.5 if q + 0.5 <= top else -0.5) for q, top in zip(start, upper))
    goal = per_joint('goal', goal, n)
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f'duration must be > 0 s, got {duration}')
    gains = default_gains(model, start, bandwidth)
    kp = gains[0] if kp is None else per_joint('kp', kp, n, 0.0)
    kd = gains[1] if kd is None else per_joint('kd', kd, n, 0.0)
    options = SimOptions(viscous_friction=per_joint('viscous', viscous, n, 0.0),
                         coulomb_friction=per_joint('coulomb', coulomb, n, 0.0),
                         extra_payload_mass=float(payload_mass), payload_link=payload_link,
                         extra_payload_offset=tuple(payload_offset), timestep=timestep)
    study = UrdfStudy(path, text, model, Motion(list(start), list(goal), float(duration)),
                      kp, kd, options)
    SimArm(model, options, urdf_text=text)       # refuses a bad payload link or option now
    return study


def run_urdf(study: UrdfStudy, use_feedforward=True, options=None, kp=None,
             kd=None, feedforward=None) -> CaseResult:
    """
    Run the study's motion on its arm (``options`` default: the study's).

    ``feedforward``: the DynamicsModel whose TOTAL the controller adds (default: the study's
    own model, the URDF the arm is built from), e.g. an identified URDF's.
    """
    options = study.options if options is None else options
    arm = SimArm(study.model, options, q0=study.motion.start, urdf_text=study.text)
    return run_motion(study.model.robot_name or 'urdf', study.motion,
                      feedforward or study.model, arm, study.kp if kp is None else kp,
                      study.kd if kd is None else kd, use_feedforward)


def _deg(values):
    return [math.degrees(v) for v in values]


def open_loop_table(params, cases):
    """Run the open-loop study; return (Markdown lines, results)."""
    lines = ['| case | final err. j1 [deg] | final err. j2 [deg] | peak err. j1 [deg] '
             '| peak err. j2 [deg] |', '|---|---|---|---|---|']
    results = {}
    for case in cases:
        result = open_loop(case, params)
        results[case] = result
        final, peak = _deg(result.final), _deg(result.peak)
        lines.append(f'| {case} | {final[0]:.4f} | {final[1]:.4f} | {peak[0]:.4f} '
                     f'| {peak[1]:.4f} |')
    return lines, results


def closed_loop_table(params, cases, options, kp=DEFAULT_KP, kd=DEFAULT_KD):
    """Run PD and PD + feedforward on every case; return (Markdown lines, results)."""
    lines = ['| case | RMS j1 PD [deg] | RMS j1 PD+FF [deg] | RMS j2 PD [deg] '
             '| RMS j2 PD+FF [deg] | peak j1 PD / PD+FF [deg] | peak j2 PD / PD+FF [deg] '
             '| RMS factor j1 | RMS factor j2 |', '|---|---|---|---|---|---|---|---|---|']
    results = {}
    for case in cases:
        pd = closed_loop(case, params, options, kp, kd, use_feedforward=False)
        ff = closed_loop(case, params, options, kp, kd, use_feedforward=True)
        results[case] = (pd, ff)
        rms_pd, rms_ff = _deg(pd.rms), _deg(ff.rms)
        peak_pd, peak_ff = _deg(pd.peak), _deg(ff.peak)
        factor = [f'{a / b:.1f}' if a > 1e-9 else 'n/a (no error)'
                  for a, b in zip(pd.rms, ff.rms)]
        lines.append(
            f'| {case} | {rms_pd[0]:.4f} | {rms_ff[0]:.4f} | {rms_pd[1]:.4f} '
            f'| {rms_ff[1]:.4f} | {peak_pd[0]:.4f} / {peak_ff[0]:.4f} '
            f'| {peak_pd[1]:.4f} / {peak_ff[1]:.4f} | {factor[0]} | {factor[1]} |')
    return lines, results


def reduction_summary(results, cases):
    """Return one line with the range of the RMS reduction factors, per joint and overall."""
    pd_rms = np.array([results[c][0].rms for c in cases])
    ff_rms = np.array([results[c][1].rms for c in cases])
    parts = []
    for j in range(2):
        moving = pd_rms[:, j] > 1e-9
        factors = pd_rms[moving, j] / ff_rms[moving, j]
        parts.append(f'joint {j + 1} {factors.min():.1f} to {factors.max():.1f}')
    both = np.sqrt((pd_rms ** 2).sum(1) / (ff_rms ** 2).sum(1))
    return (f'RMS reduction factor PD / (PD + FF): {", ".join(parts)}; both joints together '
            f'(root of summed squares) {both.min():.1f} to {both.max():.1f}')


def urdf_table(study: UrdfStudy):
    """Run PD and PD + feedforward on the URDF arm; return (Markdown lines, (pd, ff))."""
    pd = run_urdf(study, use_feedforward=False)
    ff = run_urdf(study, use_feedforward=True)
    lines = ['| joint | RMS PD [deg] | RMS PD+FF [deg] | peak PD [deg] | peak PD+FF [deg] '
             '| RMS factor |', '|---|---|---|---|---|---|']
    for j, name in enumerate(study.model.joint_names):
        rms_pd, rms_ff, peak_pd, peak_ff = _deg((pd.rms[j], ff.rms[j], pd.peak[j], ff.peak[j]))
        factor = f'{pd.rms[j] / ff.rms[j]:.1f}' if pd.rms[j] > 1e-9 else 'n/a (no error)'
        lines.append(f'| {name} | {rms_pd:.4f} | {rms_ff:.4f} | {peak_pd:.4f} | {peak_ff:.4f} '
                     f'| {factor} |')
    return lines, (pd, ff)


def feedforward_table(study: UrdfStudy, other, label: str):
    """Compare PD + the study model's feedforward with PD + ``other``'s; (lines, runs)."""
    if tuple(other.joint_names) != tuple(study.model.joint_names):
        raise ValueError(f'the feedforward model {label!r} computes {list(other.joint_names)},'
                         f' the arm moves {list(study.model.joint_names)}')
    own = run_urdf(study)
    given = run_urdf(study, feedforward=other)
    lines = [f'| joint | RMS PD+FF [deg] | RMS PD+FF of {label} [deg] | peak PD+FF [deg] | '
             f'peak PD+FF of {label} [deg] |', '|---|---|---|---|---|']
    for j, name in enumerate(study.model.joint_names):
        values = _deg((own.rms[j], given.rms[j], own.peak[j], given.peak[j]))
        lines.append(f'| {name} | ' + ' | '.join(f'{v:.4f}' for v in values) + ' |')
    return lines, (own, given)


def urdf_conditions(study: UrdfStudy, gains_note='') -> str:
    """Return one paragraph saying what the URDF study ran."""
    def values(vector, digits=4):
        return '[' + ', '.join(f'{v:.{digits}g}' for v in vector) + ']'
    options, motion = study.options, study.motion
    link = options.payload_link or 'the child link of the last joint'
    where = (f'offset {values(options.extra_payload_offset)} m'
             if options.extra_payload_offset else 'at its origin')
    return (f'URDF {study.model.robot_name!r}, {study.model.n} joints '
            f'({", ".join(study.model.joint_names)}), gravity {values(study.model.gravity)} '
            f'm/s^2. Motion: bang-bang from {values(motion.start)} to {values(motion.goal)} rad '
            f'in {motion.duration:g} s, setpoints and feedforward at 1 kHz, MuJoCo '
            f'{options.integrator} at {options.timestep * 1e3:g} ms. Gains kp = '
            f'{values(study.kp)} N m/rad, kd = {values(study.kd)} N m s/rad{gains_note}. The '
            'simulated arm has what the model does not know: viscous friction '
            f'{values(options.viscous_friction)} N m s/rad, '
            f'Coulomb friction {values(options.coulomb_friction)} N m and a payload of '
            f'{options.extra_payload_mass:g} kg on {link} ({where}). Errors '
            'are |q - q_des| over [0, T].')
