"""
Figures of a run's bag, drawn like the paper's: torque parts vs angle and vs time, motion.

:func:`load_run` reads a bag into :class:`RunData`; :func:`torque_vs_time`,
:func:`torque_vs_angle` and :func:`motion_vs_time` return matplotlib ``Figure`` objects (Agg,
no display, no pyplot state), so the drawn data can be read back with
``fig.axes[0].get_lines()[i].get_xdata()`` / ``get_ydata()``.  :func:`figure_plan` lists
every figure of a run with a file name that carries the paper's figure number where the
paper has that figure (``fig22_tau1_vs_theta1.png``); the others are named
``run-<case>_...`` (or ``<bag>_...`` for a bag that names no paper case).

:func:`figure_plan` keeps these per-joint files for a bag of two joints.  A bag of any other
number of joints n (a URDF arm) gets one figure per quantity instead, with one panel per
joint (``<bag>_tau_vs_t.png``, ``<bag>_tau_vs_theta<k>.png``, ``<bag>_theta_vs_t.png``,
``<bag>_qd_vs_t.png``, ``<bag>_qdd_vs_t.png``); each torque panel holds the five parts as the
paper draws them.  Titles name the robot the bag was computed for (plots/robot_identity.py).

:func:`missing_data` names what a bag lacks for the figures (the setpoints, or any of the five
torque topics); the tools refuse such a bag (:class:`MissingDataError`, exit 2) instead of
drawing empty figures.  A bag whose recording was cut short carries ``RunData.partial`` (the
line to show) and says "PARTIAL bag" in every figure title.
"""

import json
import math
import os
from typing import NamedTuple, Optional

import matplotlib
matplotlib.use('Agg')
from matplotlib.figure import Figure  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402,I100

from ..bag.completeness import partial_line  # noqa: E402
from ..bag.reader import BagReader  # noqa: E402
from ..bag.typestore import BagError  # noqa: E402
from ..bag.writer import is_bag_dir  # noqa: E402
from ..interface import stamp_to_ns  # noqa: E402
from ..model.paper_cases import PAPER_CASES  # noqa: E402
from ..model.torque_split import PART_LABELS, PARTS  # noqa: E402
from .robot_identity import bag_robot, paper_parameters_text, PARAMETERS_KEY, Robot  # noqa

__all__ = ['FigureSpec', 'MissingDataError', 'RunData', 'draw', 'figure_plan', 'find_bags',
           'load_run', 'missing_data', 'motion_panels', 'motion_vs_time', 'PAPER_JOINTS',
           'require_figure_data', 'robot_text', 'run_robot_text', 'save_figures',
           'torque_panels', 'torque_vs_angle', 'torque_vs_time']

SETPOINT_TOPICS = ('/joint_setpoints', '/joint_states')
TRAJECTORY_TOPIC = '/joint_setpoint_trajectory'
TORQUE_TOPICS = {'total': '/feedforward_effort', 'acc': '/feedforward_effort/acc',
                 'cent': '/feedforward_effort/cent', 'cor': '/feedforward_effort/cor',
                 'grv': '/feedforward_effort/grv'}
#: Part -> line colour (TOTAL drawn thick and black, as the eye looks for it first).
COLOURS = {'acc': 'tab:blue', 'cent': 'tab:orange', 'cor': 'tab:green', 'grv': 'tab:red',
           'total': 'black'}
#: Default figure size: 640 x 480 pixels at 80 dpi.
FIGSIZE = (8.0, 6.0)
DPI = 80
#: Joints of a bag drawn one figure per joint, as the paper draws its arm (else: panels).
PAPER_JOINTS = 2
#: Size of one panel of an n-joint figure [in]; panels in 1 column up to 3 joints, else 2.
PANEL_SIZE = (6.0, 2.4)

_MOTION = {
    'position': ('theta', r'$\theta_{j}$ [deg]', 'joint angle'),
    'velocity': ('qd', r'$\dot\theta_{j}$ [deg/s]', 'joint velocity'),
    'acceleration': ('qdd', r'$\ddot\theta_{j}$ [deg/s$^2$]', 'joint acceleration'),
}

# Paper figure numbers: case -> {(kind, joint index): figure}.  kind: 'angle' (torque vs the
# moving joint's angle), 'time' (torque vs t), or a motion quantity.  Figs. 7-9 follow the
# text's order "acceleration, velocity, displacement".
PAPER_FIGURES = {
    'fig05': {('angle', 1): 5, ('time', 1): 6, ('acceleration', 1): 7, ('velocity', 1): 8,
              ('position', 1): 9},
    'fig26': {('angle', 0): 26, ('time', 1): 27},
    'fig36': {('angle', 0): 36, ('time', 0): 37, ('time', 1): 38},
}
for _n in (10, 13, 16, 19):
    PAPER_FIGURES[f'fig{_n:02d}'] = {('angle', 0): _n, ('time', 0): _n + 1, ('time', 1): _n + 2}
for _n in (22, 28, 32):
    PAPER_FIGURES[f'fig{_n:02d}'] = {('angle', 0): _n, ('time', 0): _n + 1, ('angle', 1): _n + 2,
                                     ('time', 1): _n + 3}


class RunData(NamedTuple):
    """
    Joint data of one bag, in SI units, joints in the order of the setpoint messages.

    ``joint_names`` are the n joints of the setpoints that the feedforward computed (all of
    them when it has no torque topic).  ``t`` [s] and ``q`` / ``qd`` / ``qdd`` (N, n) are the
    setpoints (``qdd`` from the trajectory topic's accelerations when recorded, else the
    backward difference of the velocity); ``torque_t`` [s] and ``torques`` (part -> (M, n)
    [N m]) the feedforward.  Time zero is the first setpoint's header stamp.  ``partial`` is
    the "bag is PARTIAL: ..." line of a recording that was cut short (see
    bag/completeness.py), else None; ``robot`` the :class:`~.robot_identity.Robot` of the bag.
    """

    path: str
    name: str
    case: Optional[str]
    parameters: dict
    joint_names: list
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    torque_t: np.ndarray
    torques: dict
    partial: Optional[str] = None
    robot: Optional[Robot] = None

    @property
    def moving_joint(self) -> int:
        """Index of the joint the paper plots torques against (largest travel; first on ties)."""
        if self.case in PAPER_CASES and len(self.joint_names) == PAPER_JOINTS:
            return PAPER_CASES[self.case].moving_joint
        if len(self.q) == 0:
            return 0
        travel = np.nan_to_num(np.abs(self.q[-1] - self.q[0]), nan=-1.0)
        return int(np.flatnonzero(travel >= travel.max() - 1e-12)[0])

    def torque_angles(self, joint: int) -> np.ndarray:
        """Return the angle [rad] of ``joint`` at each torque sample (interpolated on stamps)."""
        if len(self.t) == 0:
            return np.full(len(self.torque_t), math.nan)
        return np.interp(self.torque_t, self.t, self.q[:, joint])


def _stamp_ns(msg):
    return stamp_to_ns(msg.header.stamp)


def _by_name(names, values, joint_names):
    values = np.asarray(values, dtype=float)
    row = np.full(len(joint_names), math.nan)
    if len(values) != len(names):
        return row
    index = {n: i for i, n in enumerate(names)}
    for k, joint in enumerate(joint_names):
        if joint in index:
            row[k] = values[index[joint]]
    return row


def load_run(path) -> RunData:
    """Read the setpoints and feedforward torques of the bag at ``path``; raises BagError."""
    with BagReader(path) as reader:
        custom = reader.custom_data
        partial = partial_line(custom)
        try:
            parameters = json.loads(custom.get(PARAMETERS_KEY, '{}'))
        except ValueError:
            parameters = {}
        if not isinstance(parameters, dict):
            parameters = {}
        setpoint_topic = next((t for t in SETPOINT_TOPICS if t in reader.topics), None)
        wanted = [t for t in [setpoint_topic, TRAJECTORY_TOPIC, *TORQUE_TOPICS.values()]
                  if t is not None and t in reader.topics]
        raw_setpoints, accelerations, raw_torques = [], {}, {p: [] for p in TORQUE_TOPICS}
        topic_part = {v: k for k, v in TORQUE_TOPICS.items()}
        for message in (reader.messages(wanted) if wanted else ()):
            msg = message.msg
            if message.topic == TRAJECTORY_TOPIC:
                if msg.points and len(msg.points[0].accelerations):
                    accelerations[_stamp_ns(msg)] = (list(msg.joint_names),
                                                     msg.points[0].accelerations)
            elif message.topic == setpoint_topic:
                raw_setpoints.append((_stamp_ns(msg), list(msg.name), msg.position,
                                      msg.velocity))
            else:
                raw_torques[topic_part[message.topic]].append(
                    (_stamp_ns(msg), list(msg.name), msg.effort))
    joint_names = _run_joint_names(raw_setpoints, raw_torques)
    setpoints = [(stamp, _by_name(names, position, joint_names),
                  _by_name(names, velocity, joint_names))
                 for stamp, names, position, velocity in raw_setpoints]
    torques = {part: [(stamp, _by_name(names, effort, joint_names))
                      for stamp, names, effort in samples]
               for part, samples in raw_torques.items()}
    setpoints.sort(key=lambda s: s[0])
    stamps = np.array([s[0] for s in setpoints], dtype=np.int64)
    starts = [s[0] for s in setpoints] or [v[0][0] for v in torques.values() if v] or [0]
    t0 = min(starts) if not setpoints else setpoints[0][0]
    t = (stamps - t0) * 1e-9
    q = np.array([s[1] for s in setpoints]).reshape(-1, len(joint_names))
    qd = np.array([s[2] for s in setpoints]).reshape(-1, len(joint_names))
    if setpoints and all(s[0] in accelerations for s in setpoints):
        qdd = np.array([_by_name(*accelerations[s[0]], joint_names) for s in setpoints])
    else:
        qdd = np.zeros_like(qd)
        if len(t) > 1:
            dt = np.diff(t)[:, None]
            qdd[1:] = np.divide(np.diff(qd, axis=0), dt, out=np.zeros_like(qd[1:]),
                                where=dt > 0)
    parts, torque_t = {}, None
    for part in PARTS:
        samples = sorted(torques.get(part, ()), key=lambda s: s[0])
        if not samples:
            continue
        times = (np.array([s[0] for s in samples], dtype=np.int64) - t0) * 1e-9
        if torque_t is None:
            torque_t = times
        values = np.array([s[1] for s in samples]).reshape(-1, len(joint_names))
        if len(times) != len(torque_t) or np.any(times != torque_t):
            # A part recorded on other stamps than TOTAL: put it on TOTAL's stamps.
            values = np.column_stack([np.interp(torque_t, times, values[:, k])
                                      for k in range(values.shape[1])])
        parts[part] = values
    name = os.path.basename(os.path.normpath(str(path)))
    case = parameters.get('case')
    return RunData(str(path), name, case if isinstance(case, str) else None, parameters,
                   joint_names, t, q, qd, qdd,
                   torque_t if torque_t is not None else np.zeros(0), parts, partial,
                   bag_robot(custom))


def _run_joint_names(setpoints, torques) -> list:
    """Return the setpoints' joints that the torques cover, in the setpoints' order."""
    setpoint_names = setpoints[0][1] if setpoints else []
    first = next((torques[p][0] for p in TORQUE_TOPICS if torques.get(p)), None)
    torque_names = first[1] if first is not None else []
    covered = [n for n in setpoint_names if n in torque_names]
    return covered or list(setpoint_names) or list(torque_names) or ['joint1', 'joint2']


class MissingDataError(BagError):
    """A bag lacks the topics the figures need; the message names them (one line)."""


def missing_data(run: RunData) -> list:
    """Return the topics (or topic choices) without messages that the figures need."""
    missing = []
    if len(run.t) == 0:
        missing.append(' or '.join(SETPOINT_TOPICS))
    missing += [TORQUE_TOPICS[p] for p in PARTS if p not in run.torques]
    return missing


def require_figure_data(run: RunData):
    """Raise :class:`MissingDataError` naming what the bag of ``run`` lacks for the figures."""
    missing = missing_data(run)
    if missing:
        raise MissingDataError(
            f'bag {run.path} has no messages on {", ".join(missing)}: the figures need the '
            f'setpoints ({" or ".join(SETPOINT_TOPICS)}) and all five torque topics '
            f'({", ".join(TORQUE_TOPICS[p] for p in PARTS)})')


def robot_text(parameters: dict) -> str:
    """Return one line naming the robot parameters a bag recorded (or saying they are missing)."""
    text = paper_parameters_text(parameters)
    if isinstance(parameters.get('rate'), (int, float)) and not text.endswith('in the bag'):
        text += f', {parameters["rate"]:g} Hz'
    return text


def run_robot_text(run: RunData) -> str:
    """Return one line naming the robot of ``run``: its URDF, else the paper arm's parameters."""
    if run.robot is None or run.robot.model != 'urdf':
        return robot_text(run.parameters)
    rate = run.parameters.get('rate')
    return run.robot.text + (f', {rate:g} Hz' if isinstance(rate, (int, float)) else '')


def _case_text(run: RunData) -> str:
    if run.case in PAPER_CASES:
        return f'{run.case} (paper Figs. {PAPER_CASES[run.case].figures})'
    return run.case or run.name


def _new_figure(run: RunData, what: str, figure_number=None):
    fig = Figure(figsize=FIGSIZE, dpi=DPI)
    ax = fig.add_subplot(1, 1, 1)
    paper = f' - cf. paper Fig. {figure_number}' if figure_number else ''
    partial = ' - PARTIAL bag (recording cut short)' if run.partial else ''
    ax.set_title(f'{_case_text(run)}: {what}{paper}{partial}\n{run_robot_text(run)}',
                 fontsize=9)
    ax.grid(True, alpha=0.3)
    return fig, ax


def _torque_lines(ax, x, run: RunData, joint: int, legend=True):
    for part in PARTS:
        if part in run.torques:
            ax.plot(x, run.torques[part][:, joint], label=PART_LABELS[part],
                    color=COLOURS[part], linewidth=2.0 if part == 'total' else 1.2)
    ax.set_ylabel(rf'$\tau_{{{joint + 1}}}$ [N·m]')
    if legend:
        ax.legend(loc='best', fontsize=8)


def torque_vs_time(run: RunData, joint: int, figure_number=None) -> Figure:
    """Return the figure of joint ``joint``'s torque parts (ACC ... TOTAL) against time."""
    fig, ax = _new_figure(run, f'tau{joint + 1} vs t', figure_number)
    _torque_lines(ax, run.torque_t, run, joint)
    ax.set_xlabel('t [s]')
    return fig


def torque_vs_angle(run: RunData, joint: int, angle_joint=None, figure_number=None) -> Figure:
    """Return the figure of joint ``joint``'s torque parts against a joint angle [deg]."""
    angle_joint = run.moving_joint if angle_joint is None else angle_joint
    fig, ax = _new_figure(run, f'tau{joint + 1} vs theta{angle_joint + 1}', figure_number)
    _torque_lines(ax, np.degrees(run.torque_angles(angle_joint)), run, joint)
    ax.set_xlabel(rf'$\theta_{angle_joint + 1}$ [deg]')
    return fig


def motion_vs_time(run: RunData, joint: int, quantity: str, figure_number=None) -> Figure:
    """Return the figure of a joint's angle, velocity or acceleration (degrees) against time."""
    if quantity not in _MOTION:
        raise ValueError(f'quantity must be one of {", ".join(_MOTION)}, got {quantity!r}')
    short, label, what = _MOTION[quantity]
    values = {'position': run.q, 'velocity': run.qd, 'acceleration': run.qdd}[quantity]
    fig, ax = _new_figure(run, f'{what} {short}{joint + 1} vs t', figure_number)
    ax.plot(run.t, np.degrees(values[:, joint]), color='tab:blue',
            label=f'{short}{joint + 1}')
    ax.set_xlabel('t [s]')
    ax.set_ylabel(label.format(j=joint + 1))
    ax.legend(loc='best', fontsize=8)
    return fig


def _panel_figure(run: RunData, what: str):
    """Return a figure with one panel (axes) per joint of ``run``, and the panels."""
    n = len(run.joint_names)
    ncols = 1 if n <= 3 else 2
    nrows = math.ceil(n / ncols)
    height = PANEL_SIZE[1] * nrows + 0.8
    fig = Figure(figsize=(PANEL_SIZE[0] * ncols, height), dpi=DPI)
    # Fixed margins (constrained layout would double the drawing time of 6 panels).
    fig.subplots_adjust(left=0.09 / ncols + 0.03, right=0.98, bottom=0.5 / height,
                        top=1.0 - 0.75 / height, wspace=0.25, hspace=0.55)
    axes = [fig.add_subplot(nrows, ncols, k + 1) for k in range(n)]
    partial = ' - PARTIAL bag (recording cut short)' if run.partial else ''
    fig.suptitle(f'{_case_text(run)}: {what}{partial}\n{run_robot_text(run)}', fontsize=9)
    for k, ax in enumerate(axes):
        ax.set_title(f'joint {k + 1}: {run.joint_names[k]}', fontsize=8)
        ax.grid(True, alpha=0.3)
    return fig, axes


def torque_panels(run: RunData, against: str = 'time') -> Figure:
    """
    Return the torque parts (ACC ... TOTAL) of every joint, one panel per joint.

    ``against`` is ``'time'`` or ``'angle'`` (the moving joint's angle [deg]).
    """
    if against not in ('time', 'angle'):
        raise ValueError(f"against must be 'time' or 'angle', got {against!r}")
    moving = run.moving_joint
    if against == 'time':
        fig, axes = _panel_figure(run, 'joint torques vs t')
        x, xlabel = run.torque_t, 't [s]'
    else:
        fig, axes = _panel_figure(run, f'joint torques vs theta{moving + 1}')
        x = np.degrees(run.torque_angles(moving))
        xlabel = rf'$\theta_{{{moving + 1}}}$ [deg]'
    for joint, ax in enumerate(axes):
        _torque_lines(ax, x, run, joint, legend=joint == 0)
        ax.set_xlabel(xlabel)
    return fig


def motion_panels(run: RunData, quantity: str) -> Figure:
    """Return every joint's angle, velocity or acceleration (degrees) vs time, a panel each."""
    if quantity not in _MOTION:
        raise ValueError(f'quantity must be one of {", ".join(_MOTION)}, got {quantity!r}')
    short, label, what = _MOTION[quantity]
    values = {'position': run.q, 'velocity': run.qd, 'acceleration': run.qdd}[quantity]
    fig, axes = _panel_figure(run, f'{what}s vs t')
    for joint, ax in enumerate(axes):
        ax.plot(run.t, np.degrees(values[:, joint]), color='tab:blue',
                label=f'{short}{joint + 1}')
        ax.set_xlabel('t [s]')
        ax.set_ylabel(label.format(j=joint + 1))
    return fig


class FigureSpec(NamedTuple):
    """
    One figure of a run: file name, kind ('angle', 'time' or a motion quantity), joint.

    ``joint`` None: one panel per joint (a bag of other than two joints).
    """

    filename: str
    kind: str
    joint: int
    paper_figure: Optional[int]


def figure_plan(run: RunData) -> list:
    """
    Return the :class:`FigureSpec` of every figure of ``run``, paper figures first.

    Two joints: one figure per joint and quantity.  Other joint counts: one figure per
    quantity, one panel per joint (``joint`` None).
    """
    numbers = PAPER_FIGURES.get(run.case, {})
    moving = run.moving_joint
    if len(run.joint_names) != PAPER_JOINTS:
        prefix = f'run-{run.case}_' if run.case in PAPER_CASES else f'{run.name}_'
        stems = {'angle': f'tau_vs_theta{moving + 1}', 'time': 'tau_vs_t',
                 'position': 'theta_vs_t', 'velocity': 'qd_vs_t', 'acceleration': 'qdd_vs_t'}
        return [FigureSpec(prefix + stem + '.png', kind, None, None)
                for kind, stem in stems.items()
                if run.torques or kind not in ('angle', 'time')]
    specs = []
    for joint in range(2):
        stems = {'angle': f'tau{joint + 1}_vs_theta{moving + 1}',
                 'time': f'tau{joint + 1}_vs_t',
                 'position': f'theta{joint + 1}_vs_t',
                 'velocity': f'qd{joint + 1}_vs_t',
                 'acceleration': f'qdd{joint + 1}_vs_t'}
        for kind, stem in stems.items():
            if kind in ('angle', 'time') and not run.torques:
                continue
            number = numbers.get((kind, joint))
            if number is not None:
                prefix = f'fig{number:02d}_'
            elif run.case in PAPER_CASES:
                prefix = f'run-{run.case}_'
            else:
                prefix = f'{run.name}_'
            specs.append(FigureSpec(prefix + stem + '.png', kind, joint, number))
    specs.sort(key=lambda s: (s.paper_figure is None, s.paper_figure or 0, s.filename))
    return specs


def draw(run: RunData, spec: FigureSpec) -> Figure:
    """Return the figure ``spec`` of ``run``."""
    if spec.joint is None:
        if spec.kind in ('angle', 'time'):
            return torque_panels(run, spec.kind)
        return motion_panels(run, spec.kind)
    if spec.kind == 'angle':
        return torque_vs_angle(run, spec.joint, figure_number=spec.paper_figure)
    if spec.kind == 'time':
        return torque_vs_time(run, spec.joint, figure_number=spec.paper_figure)
    return motion_vs_time(run, spec.joint, spec.kind, figure_number=spec.paper_figure)


def save_figures(run: RunData, output_dir, dpi=DPI, progress=None) -> list:
    """Draw every figure of ``run`` into ``output_dir`` as PNG; return ``[(spec, path)]``."""
    os.makedirs(output_dir, exist_ok=True)
    plan = figure_plan(run)
    written = []
    for i, spec in enumerate(plan, 1):
        path = os.path.join(output_dir, spec.filename)
        fig = draw(run, spec)
        fig.savefig(path, dpi=dpi, format='png')
        written.append((spec, path))
        if progress is not None:
            progress(i, len(plan))
    return written


def find_bags(path) -> list:
    """
    Return the bags at ``path``: itself if it is a bag, else its sub-folders that are bags.

    A bare ``.mcap`` / ``.db3`` file counts as a bag.  Sorted by name; raises
    FileNotFoundError when ``path`` does not exist.
    """
    path = str(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f'no such bag or folder: {path}')
    if os.path.isfile(path) or is_bag_dir(path):
        return [path]
    return [os.path.join(path, name) for name in sorted(os.listdir(path))
            if is_bag_dir(os.path.join(path, name))]


def load_figure_runs(path, prog, err) -> list:
    """
    Load every bag under ``path`` for figures; say on ``err`` which are partial.

    Raises FileNotFoundError when there is no bag, and the error of
    :func:`require_figure_data` when one lacks a topic, before anything is drawn.
    """
    bags = find_bags(path)
    if not bags:
        raise FileNotFoundError(f'{path} holds no bag')
    runs = [load_run(bag) for bag in bags]
    for run in runs:
        require_figure_data(run)
    for run in runs:
        if run.partial:
            print(f'{prog}: {run.path}: {run.partial}', file=err, flush=True)
    return runs
