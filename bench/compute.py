"""Compute benchmarks: the ACC/CENT/COR/GRV/TOTAL split, one sample and a batch."""

import time
import timeit

import numpy as np

from twolink_dynamics.model.robot_params import RobotParams
from twolink_dynamics.model.torque_split import torque_split, torque_split_one
from twolink_dynamics.tools.write_urdf import paper_arm_urdf


def random_states(n, seed=1):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.uniform(-2.0, 2.0, (n, 2))
    qdd = rng.uniform(-5.0, 5.0, (n, 2))
    return q, qd, qdd


def make_pinocchio_split(params):
    """Return the split from Pinocchio's Python API: five calls per state."""
    import pinocchio as pin
    # The paper arm's URDF, as write_urdf makes config/paper_arm.urdf; z0 of (2.1) points down.
    model = pin.buildModelFromXML(paper_arm_urdf(params))
    model.gravity.linear = np.array([0.0, 0.0, -params.g])
    data = model.createData()
    zero = np.zeros(2)
    e1 = np.array([1.0, 0.0])
    e2 = np.array([0.0, 1.0])
    rnea = pin.rnea
    gravity_fn = pin.computeGeneralizedGravity

    def split(angles, qd, qdd):
        # The URDF's joints are continuous: Pinocchio's configuration is (cos, sin) per joint.
        q = np.array([np.cos(angles[0]), np.sin(angles[0]), np.cos(angles[1]), np.sin(angles[1])])
        grv = gravity_fn(model, data, q).copy()
        acc = rnea(model, data, q, zero, qdd) - grv
        velocity = rnea(model, data, q, qd, zero) - grv
        cent = (rnea(model, data, q, qd * e1, zero) - grv
                + rnea(model, data, q, qd * e2, zero) - grv)
        cor = velocity - cent
        return acc, cent, cor, grv, acc + velocity + grv
    return split


def make_rtb_split(params):
    """Return the split from Robotics Toolbox (DHRobot.rne), or None if unavailable."""
    try:
        import roboticstoolbox as rtb
    except Exception as exc:                      # noqa: B902 - any import failure
        return None, f'import roboticstoolbox failed: {exc!r}'
    perpendicular1 = params.i1 / 2.0 + params.m1 * params.d1 ** 2 / 12.0
    rod = params.m2 * params.a2 ** 2 / 12.0
    link1 = rtb.RevoluteDH(d=params.d1, a=0.0, alpha=-np.pi / 2, m=params.m1,
                           r=[0.0, params.d1 / 2.0, 0.0],
                           I=[perpendicular1, params.i1, perpendicular1, 0, 0, 0])
    link2 = rtb.RevoluteDH(d=0.0, a=params.a2, alpha=0.0, m=params.m2,
                           r=[-params.a2 / 2.0, 0.0, 0.0], I=[0.0, rod, rod, 0, 0, 0])
    robot = rtb.DHRobot([link1, link2], name='twolink', gravity=[0.0, 0.0, params.g])
    zero = np.zeros(2)
    no_gravity = [0.0, 0.0, 0.0]

    def split(q, qd, qdd):
        grv = robot.rne(q, zero, zero)
        acc = robot.rne(q, zero, qdd, gravity=no_gravity)
        velocity = robot.rne(q, qd, zero, gravity=no_gravity)
        cent = (robot.rne(q, qd * [1.0, 0.0], zero, gravity=no_gravity)
                + robot.rne(q, qd * [0.0, 1.0], zero, gravity=no_gravity))
        return acc, cent, velocity - cent, grv, acc + velocity + grv
    return split, f'roboticstoolbox-python DHRobot.rne (fast C rne: {robot._hasdynamics})'


def check_agreement(params, split, q, qd, qdd):
    """Largest difference [N m] between a peer's split and torque_split, over the states."""
    ours = torque_split(params, q, qd, qdd)
    worst = 0.0
    for k in range(len(q)):
        theirs = split(q[k], qd[k], qdd[k])
        for a, b in zip(theirs, ours):
            worst = max(worst, float(np.max(np.abs(np.asarray(a) - b[k]))))
    return worst


def per_call(fn, number, repeat):
    """Seconds per call: (min, median) over ``repeat`` runs of ``number`` calls."""
    times = np.array(timeit.repeat(fn, number=number, repeat=repeat)) / number
    return float(times.min()), float(np.median(times))


def one_sample(params, quick=False):
    """Time one split of one state: ours (as the node calls it) against the peers."""
    q, qd, qdd = random_states(64, seed=2)
    states_np = [(q[k].copy(), qd[k].copy(), qdd[k].copy()) for k in range(len(q))]
    states_py = [(tuple(map(float, a)), tuple(map(float, b)), tuple(map(float, c)))
                 for a, b, c in states_np]
    results = {}
    repeat = 5 if quick else 15

    def loop(fn, states):
        def run():
            for a, b, c in states:
                fn(a, b, c)
        return run

    def ours():
        for a, b, c in states_py:
            torque_split_one(params, a, b, c)
    n_states = len(states_py)
    results['torque_split_one'] = per_call(ours, 200, repeat)
    pin_split = make_pinocchio_split(params)
    results['pinocchio'] = per_call(loop(pin_split, states_np), 40, repeat)
    rtb_split, rtb_note = make_rtb_split(params)
    agreement = {'pinocchio': check_agreement(params, pin_split, q, qd, qdd)}
    if rtb_split is not None:
        try:
            agreement['rtb'] = check_agreement(params, rtb_split, q, qd, qdd)
            results['rtb'] = per_call(loop(rtb_split, states_np), 4, repeat)
        except Exception as exc:                  # noqa: B902 - report, do not crash
            rtb_note = f'{rtb_note}; failed: {exc!r}'
    # ours again, to show the spread between two measurements of the same thing
    results['torque_split_one (again)'] = per_call(ours, 200, repeat)
    return {name: (lo / n_states, med / n_states) for name, (lo, med) in results.items()}, \
        agreement, rtb_note


def batch(params, quick=False):
    """Split of 10^6 states: vectorised torque_split against the peers looped."""
    n = 10 ** 5 if quick else 10 ** 6
    q, qd, qdd = random_states(n, seed=3)
    repeat = 3 if quick else 5
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        torque_split(params, q, qd, qdd)
        times.append(time.perf_counter() - start)
    results = {'torque_split (vectorised)': (min(times) / n, float(np.median(times)) / n, n)}
    pin_split = make_pinocchio_split(params)
    n_pin = 20000 if quick else 200000
    times = []
    for _ in range(3):
        start = time.perf_counter()
        for k in range(n_pin):
            pin_split(q[k], qd[k], qdd[k])
        times.append(time.perf_counter() - start)
    results['pinocchio looped'] = (min(times) / n_pin, float(np.median(times)) / n_pin, n_pin)
    rtb_split, _ = make_rtb_split(params)
    if rtb_split is not None:
        n_rtb = 2000 if quick else 10000
        times = []
        try:
            for _ in range(3):
                start = time.perf_counter()
                for k in range(n_rtb):
                    rtb_split(q[k], qd[k], qdd[k])
                times.append(time.perf_counter() - start)
            results['rtb looped'] = (min(times) / n_rtb, float(np.median(times)) / n_rtb,
                                     n_rtb)
        except Exception:                         # noqa: B902 - reported as missing
            pass
    # ours looped with the scalar path, for reference
    n_one = 20000 if quick else 200000
    qp, qdp, qddp = q[:n_one].tolist(), qd[:n_one].tolist(), qdd[:n_one].tolist()
    times = []
    for _ in range(3):
        start = time.perf_counter()
        for k in range(n_one):
            torque_split_one(params, qp[k], qdp[k], qddp[k])
        times.append(time.perf_counter() - start)
    results['torque_split_one looped'] = (min(times) / n_one, float(np.median(times)) / n_one,
                                          n_one)
    return results, n


def run(quick=False):
    params = RobotParams()
    single, agreement, rtb_note = one_sample(params, quick)
    batch_results, n = batch(params, quick)
    return {'single': single, 'agreement': agreement, 'rtb_note': rtb_note,
            'batch': batch_results, 'batch_n': n}


if __name__ == '__main__':
    import pprint
    pprint.pprint(run(quick=True))
