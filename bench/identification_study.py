"""
Identify the simulated 6-joint arm and write docs/results/identification.md.

    python bench/identification_study.py [--output docs/results/identification.md]

The arm of test/identification_arm.py (the UR5 with generic inertials) runs the excitation
trajectory in MuJoCo with friction and a 1 kg payload the model does not know; the recording
is written as a real driver might (1 kHz, jittered stamps, 3 % dropped, an extra joint, no
velocity) and identified by compare_measured; the identified URDF's feedforward is then
compared with the nominal one in closed_loop_study's controller.
"""

import argparse
import contextlib
import io
import math
import os
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [os.path.join(HERE, '..'), os.path.join(HERE, '..', 'test')]

from identification_arm import (CLOSED_LOOP_MOTION, closed_loop_rms, COULOMB,  # noqa: E402
                                generic_arm_text, MIN_SPEED, PAYLOAD_LINK, PAYLOAD_MASS,
                                PAYLOAD_OFFSET, simulate_excitation, VISCOUS)
from test_urdf_identification import messy_bag  # noqa: E402

from twolink_dynamics.model.urdf_model import UrdfChainModel  # noqa: E402
from twolink_dynamics.tools import compare_measured  # noqa: E402


def closed_loop_rows(text, nominal, identified):
    """Return Markdown rows: RMS tracking error per joint, nominal vs identified feedforward."""
    rms = closed_loop_rms(text, nominal, identified)
    rows = ['| joint | RMS error, nominal FF [deg] | RMS error, identified FF [deg] |',
            '|---|---|---|']
    for j, joint in enumerate(nominal.joint_names):
        rows.append(f'| {joint} | {math.degrees(rms["nominal"][j]):.4f} | '
                    f'{math.degrees(rms["identified"][j]):.4f} |')
    return rows, CLOSED_LOOP_MOTION


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--output', default=os.path.join(HERE, '..', 'docs', 'results',
                                                         'identification.md'))
    args = parser.parse_args()
    text = generic_arm_text()
    nominal = UrdfChainModel.from_urdf_string(text)
    recording = simulate_excitation(text)
    with tempfile.TemporaryDirectory() as folder:
        urdf = os.path.join(folder, 'arm.urdf')
        with open(urdf, 'w', encoding='utf-8') as stream:
            stream.write(text)
        bag, out = os.path.join(folder, 'recording'), os.path.join(folder, 'identified.urdf')
        messy_bag(bag, recording, nominal, np.random.default_rng(5))
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            code = compare_measured.main([bag, '--robot-description', urdf, '--window', '61',
                                          '--polyorder', '4', '--min-speed', str(MIN_SPEED),
                                          '--identify', out])
        if code:
            return code
        identified = UrdfChainModel.from_urdf_file(out)
        rows, motion = closed_loop_rows(text, nominal, identified)
    body = printed.getvalue().replace(folder, '<tmp>')
    lines = [
        '# Identification of a simulated 6-joint arm', '', 'Made by', '', '```bash',
        'python bench/identification_study.py', '```', '',
        'Arm: example-robot-data\'s UR5 with generic inertials (test/identification_arm.py). '
        'Simulated (MuJoCo, 4 kHz, PD + nominal feedforward) along the excitation trajectory '
        f'(condition number {recording.condition_number:.3g}), with viscous friction '
        f'{list(VISCOUS)} N m s/rad, Coulomb friction {list(COULOMB)} N m and a '
        f'{PAYLOAD_MASS:g} kg payload at {list(PAYLOAD_OFFSET)} m on {PAYLOAD_LINK}. '
        'Recorded at 1 kHz with +-0.25 ms stamp jitter, 3 % of the samples dropped, an extra '
        'joint, names shuffled and no velocity; identified by:', '', '```bash',
        f'compare_measured <tmp>/recording --robot-description <tmp>/arm.urdf --window 61 '
        f'--polyorder 4 --min-speed {MIN_SPEED} --identify <tmp>/identified.urdf', '```', '',
        body.strip(), '', '## Closed loop: nominal against identified feedforward', '',
        f'closed_loop_study\'s controller (run_motion), kp = 100 M_ii, kd = 20 M_ii at the '
        f'start, bang-bang from {motion.start} to {motion.goal} rad in {motion.duration:g} s, '
        'on the arm with the payload and friction above:', ''] + rows
    with open(args.output, 'w', encoding='utf-8') as stream:
        stream.write('\n'.join(lines) + '\n')
    print(f'wrote {args.output}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
