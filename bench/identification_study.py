"""
Identify the simulated 6-joint arm; write docs/results/identification.md and its figures.

    python bench/identification_study.py [--output docs/results/identification.md]

The arm of twolink_dynamics/sim/identification_experiment.py (the UR5 with generic
inertials) runs the excitation trajectory in MuJoCo with friction and a 1 kg payload the
model does not know, three times (30 s). Accuracy: the recording at 1 kHz is identified
clean and with sensor noise, and every base parameter is compared with the simulated
arm's. Real-world input: one period is written as a real driver might (jittered stamps,
3 % dropped, an extra joint, no velocity) and identified by compare_measured; the
identified URDF's feedforward is then compared with the nominal one in closed_loop_study's
controller. The figures go beside the output.
"""

import argparse
import contextlib
import io
import math
import os
import sys
import tempfile

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, '..')]

from twolink_dynamics.analysis.urdf_identification import base_parameter_set  # noqa: E402
from twolink_dynamics.model.urdf_model import UrdfChainModel  # noqa: E402
from twolink_dynamics.sim.identification_experiment import (  # noqa: E402
    CLOSED_LOOP_MOTION, closed_loop_runs, COULOMB, generic_arm_text, identify_recording,
    messy_bag, MIN_SPEED, one_period, PAYLOAD_LINK, PAYLOAD_MASS, PAYLOAD_OFFSET,
    SENSOR_NOISE, SIGNIFICANT_SHARE, simulate_excitation, VISCOUS,
)
from twolink_dynamics.tools import compare_measured  # noqa: E402

#: The two accuracy runs: label, sensor noise, Savitzky-Golay window [samples].
RUNS = (('clean', None, 41), ('sensor noise', SENSOR_NOISE, 101))


def accuracy(model, base, recording, folder):
    """Fit the recording clean and with noise; return the Markdown lines and the fits."""
    fits = {label: identify_recording(os.path.join(folder, label.replace(' ', '_')), model,
                                      base, recording, noise, window)
            for label, noise, window in RUNS}
    shares = fits['clean'].shares
    lines = [f'| base parameter | torque share | error, {RUNS[0][0]} (window {RUNS[0][2]}) | '
             f'error, {RUNS[1][0]} (window {RUNS[1][2]}) |', '|---|---|---|---|']
    for i in np.argsort(-shares):
        lines.append(f'| {base.names[i]} | {100 * shares[i]:.3g} % | '
                     + ' | '.join(f'{100 * fits[label].relative_errors[i]:.2g} %'
                                  for label, _, _ in RUNS) + ' |')
    for kind, truth in (('fv', VISCOUS), ('fc', COULOMB)):
        for j, joint in enumerate(model.joint_names):
            lines.append(f'| {kind}_{joint} | friction | ' + ' | '.join(
                f'{100 * abs(fits[label].result.friction(kind)[j] / truth[j] - 1):.2g} %'
                for label, _, _ in RUNS) + ' |')
    summary = []
    for label, _, _ in RUNS:
        fit = fits[label]
        friction = max(np.max(np.abs(fit.result.friction(kind) / np.array(truth) - 1))
                       for kind, truth in (('fv', VISCOUS), ('fc', COULOMB)))
        summary.append(
            f'- {label}: the {int(np.sum(shares >= SIGNIFICANT_SHARE))} base parameters with '
            f'a torque share >= {100 * SIGNIFICANT_SHARE:g} % within '
            f'{100 * fit.relative_errors[shares >= SIGNIFICANT_SHARE].max():.2g} %, the '
            f'{int(np.sum(shares >= 0.01))} with >= 1 % within '
            f'{100 * fit.relative_errors[shares >= 0.01].max():.2g} %; friction within '
            f'{100 * friction:.2g} %; condition number {fit.result.condition_number:.3g}')
    return summary + [''] + lines, fits


def accuracy_figure(fits, path):
    """Draw each base parameter's relative error against its torque share."""
    figure, axes = plt.subplots(figsize=(7.0, 4.5))
    for (label, _, _), marker in zip(RUNS, ('o', 'x')):
        fit = fits[label]
        axes.loglog(100 * fit.shares, 100 * np.maximum(fit.relative_errors, 1e-9), marker,
                    label=label, fillstyle='none')
    axes.axvline(100 * SIGNIFICANT_SHARE, color='gray', linestyle=':')
    for bound, text in ((0.1, '0.1 %'), (2.0, '2 %')):
        axes.axhline(bound, color='gray', linestyle='--', linewidth=0.8)
        axes.text(axes.get_xlim()[0] * 1.2, bound * 1.1, text, color='gray')
    axes.set_xlabel("torque share of the base parameter [% of a joint's RMS torque]")
    axes.set_ylabel('relative error [%]')
    axes.set_title('Identified base parameters of the simulated 6-joint arm')
    axes.legend()
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def closed_loop_section(text, nominal, identified, path):
    """Return the Markdown rows of the closed-loop comparison; draw its figure."""
    runs = closed_loop_runs(text, nominal, identified)
    rows = ['| joint | RMS error, nominal FF [deg] | RMS error, identified FF [deg] |',
            '|---|---|---|']
    for j, joint in enumerate(nominal.joint_names):
        rows.append(f'| {joint} | {math.degrees(runs["nominal"].rms[j]):.4f} | '
                    f'{math.degrees(runs["identified"].rms[j]):.4f} |')
    figure, axes = plt.subplots(2, 3, figsize=(10.0, 5.5), sharex=True)
    for j, (joint, ax) in enumerate(zip(nominal.joint_names, axes.flat)):
        for name, style in (('nominal', '-'), ('identified', '--')):
            run = runs[name].run
            ax.plot(run.t, np.degrees(run.q_des[:, j] - run.q[:, j]), style,
                    label=f'{name} feedforward')
        ax.set_title(joint, fontsize=9)
        ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel('t [s]')
    for ax in axes[:, 0]:
        ax.set_ylabel('tracking error [deg]')
    axes.flat[0].legend(fontsize=8)
    figure.suptitle('PD + feedforward on the arm with friction and an unknown payload')
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return rows


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--output', default=os.path.join(HERE, '..', 'docs', 'results',
                                                         'identification.md'))
    args = parser.parse_args()
    figures = os.path.dirname(os.path.abspath(args.output))
    text = generic_arm_text()
    nominal = UrdfChainModel.from_urdf_string(text)
    base = base_parameter_set(nominal)
    recording = simulate_excitation(text, periods=3)
    with tempfile.TemporaryDirectory() as folder:
        accuracy_lines, fits = accuracy(nominal, base, recording, folder)
        accuracy_figure(fits, os.path.join(figures, 'identification_accuracy.png'))
        urdf = os.path.join(folder, 'arm.urdf')
        with open(urdf, 'w', encoding='utf-8') as stream:
            stream.write(text)
        bag, out = os.path.join(folder, 'recording'), os.path.join(folder, 'identified.urdf')
        messy_bag(bag, one_period(recording), nominal, np.random.default_rng(5))
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            code = compare_measured.main([bag, '--robot-description', urdf, '--window', '61',
                                          '--polyorder', '4', '--min-speed', str(MIN_SPEED),
                                          '--identify', out])
        if code:
            return code
        identified = UrdfChainModel.from_urdf_file(out)
        rows = closed_loop_section(text, nominal, identified,
                                   os.path.join(figures, 'closed_loop_identified.png'))
    body = printed.getvalue().replace(folder, '<tmp>')
    motion = CLOSED_LOOP_MOTION
    lines = [
        '# Identification of a simulated 6-joint arm', '', 'Made by', '', '```bash',
        'python bench/identification_study.py', '```', '',
        "Arm: example-robot-data's UR5 with generic inertials "
        '(twolink_dynamics/sim/identification_experiment.py). '
        'Simulated in MuJoCo (RK4, 4 kHz, PD + nominal feedforward) along the excitation '
        f'trajectory (condition number {recording.condition_number:.3g}) three times (30 s), '
        f'with viscous friction {list(VISCOUS)} N m s/rad, Coulomb friction {list(COULOMB)} '
        f'N m and a {PAYLOAD_MASS:g} kg payload at {list(PAYLOAD_OFFSET)} m on '
        f'{PAYLOAD_LINK}. The effort recorded at a sample is the torque acting there (the '
        'mean of the efforts held before and after it).', '',
        '## Accuracy of the base parameters and friction', '',
        'Recorded at 1 kHz, clean and with sensor noise (standard deviations: position '
        f'{SENSOR_NOISE[0]:g} rad, velocity {SENSOR_NOISE[1]:g} rad/s, effort '
        f'{SENSOR_NOISE[2]:g} N m), accelerations by Savitzky-Golay (order 3) of the velocity, '
        f"samples slower than {MIN_SPEED} rad/s left out of a joint's friction equation. "
        "A base parameter's torque share is the RMS of its true torque over the RMS torque "
        'of a joint (the largest over the joints); a parameter that carries a small share '
        'moves the torque little, whatever its relative error. Tested in '
        '`test/unit/test_urdf_identification.py` (within 0.1 % clean and 2 % with noise, for '
        'the parameters with a share >= 5 % and for friction).', '',
        '![Relative error against torque share](identification_accuracy.png)', ''
    ] + accuracy_lines + [
        '', "## A driver's recording through compare_measured", '',
        'One period recorded at 1 kHz with +-0.25 ms stamp jitter, 3 % of the samples '
        'dropped, an extra joint, names shuffled and no velocity; identified by:', '',
        '```bash',
        f'compare_measured <tmp>/recording --robot-description <tmp>/arm.urdf --window 61 '
        f'--polyorder 4 --min-speed {MIN_SPEED} --identify <tmp>/identified.urdf', '```', '',
        body.strip(), '', '## Closed loop: nominal against identified feedforward', '',
        f"closed_loop_study's controller (run_motion), kp = 100 M_ii, kd = 20 M_ii at the "
        f'start, bang-bang from {motion.start} to {motion.goal} rad in {motion.duration:g} s, '
        'on the arm with the payload and friction above, with the URDF compare_measured '
        'wrote. The identified feedforward carries the payload; what error is left with it '
        'follows the direction of motion: friction, which the feedforward does not compute '
        '(the URDF keeps it in `<dynamics>`).', '',
        '![Tracking error, nominal and identified feedforward](closed_loop_identified.png)',
        ''] + rows
    with open(args.output, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
