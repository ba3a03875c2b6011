"""
The exact ACC/CENT/COR/GRV split of a kinematic tree in O(n) per sample, compiled by numba.

Joints are revolute or prismatic, each with one degree of freedom; joint k's parent joint
has a smaller index (Pinocchio's order).  Everything is in world-frame spatial algebra
(Featherstone, Plücker coordinates at the world origin): ``S_k`` is joint k's motion axis,
``V_k = V_parent + S_k qd_k`` body k's velocity, ``I_k`` its spatial inertia, ``Ic_k`` the
composite inertia of the subtree of k, and ``tau_i = S_i^T sum_{k in subtree(i)} F_k``.

- ACC ``= M(q) qdd``: ``F_k = I_k Aq_k`` with ``Aq_k = Aq_parent + S_k qdd_k``;
- GRV ``= g(q)``: ``tau_i = S_i^T Ic_i (0, -g)``;
- ``c(q, qd)``: ``F_k = I_k A_k + V_k x* I_k V_k`` with ``A_k = A_parent + V_parent x S_k qd_k``;
- CENT: the velocity probe ``qd_j e_j`` moves only the subtree of j, with velocity
  ``S_j qd_j`` and no acceleration, so ``c_i(qd_j e_j) = qd_j^2 S_i^T (S_j x* Ic S_j)`` with
  ``Ic = Ic_j`` when j is in the subtree of i and ``Ic = Ic_i`` when j is an ancestor of i
  (zero otherwise).  The first sum is a subtree sum; the second is linear in
  ``W_i = sum_{j ancestor of i} qd_j^2 S_j S_j^T``, a prefix sum along the path, so no pass
  per probe is needed: ``CENT_i = sum_j Gamma_i,jj qd_j^2`` in O(n);
- COR ``= c - CENT`` and TOTAL ``= ACC + c + GRV``.

Layout of the model arrays (:func:`pack_tree`): ``geometry`` (n, 46) float64 holds per joint
the unit axis in the joint frame, the joint placement in the parent joint frame (rotation
``P``, ``P K``, ``P K^2`` with ``K`` the axis' cross-product matrix, translation), and the
body's mass, centre of mass and rotational inertia about it (joint frame); ``topology``
(n, 3) int64 holds the joint kind (0 revolute, 1 prismatic), the parent index (-1: the
root) and the column of the joint in the input arrays.
"""

from typing import Sequence, Tuple

import numpy as np
from numpy.typing import ArrayLike

try:                                            # pragma: no branch
    import numba
except ImportError:                             # pragma: no cover - numba is a dependency
    numba = None

__all__ = ['COMPILED', 'GEOMETRY_WIDTH', 'REVOLUTE', 'PRISMATIC', 'pack_tree', 'split_batch',
           'split_single_into', 'workspace_size']

REVOLUTE = 0
PRISMATIC = 1
GEOMETRY_WIDTH = 46
_AXIS, _ROT, _ROT_K, _ROT_K2, _TRANS, _MASS, _COM, _INERTIA = 0, 3, 12, 21, 30, 33, 34, 37


def pack_tree(kinds: Sequence[int], parents: Sequence[int], columns: Sequence[int],
              axes: ArrayLike, rotations: ArrayLike, translations: ArrayLike,
              masses: ArrayLike, coms: ArrayLike,
              inertias: ArrayLike) -> Tuple[np.ndarray, np.ndarray]:
    """
    Return ``(geometry, topology)`` arrays of a tree for :func:`split_batch`.

    Per joint: ``kinds`` REVOLUTE or PRISMATIC; ``parents`` the index of its parent joint,
    -1 for the root (parent < child); ``columns`` its column in the q, qd, qdd arrays;
    ``axes`` (n, 3) the unit axis in the joint frame; ``rotations`` (n, 3, 3) and
    ``translations`` (n, 3) the joint placement in the parent's frame; ``masses`` (n,),
    ``coms`` (n, 3) and ``inertias`` (n, 3, 3) the body in the joint frame (rotational
    inertia about the centre of mass).
    """
    n = len(kinds)
    axes = np.asarray(axes, dtype=float).reshape(n, 3)
    rotations = np.asarray(rotations, dtype=float).reshape(n, 3, 3)
    geometry = np.zeros((n, GEOMETRY_WIDTH))
    for k in range(n):
        x, y, z = axes[k]
        cross = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        geometry[k, _AXIS:_AXIS + 3] = axes[k]
        geometry[k, _ROT:_ROT + 9] = rotations[k].ravel()
        geometry[k, _ROT_K:_ROT_K + 9] = (rotations[k] @ cross).ravel()
        geometry[k, _ROT_K2:_ROT_K2 + 9] = (rotations[k] @ cross @ cross).ravel()
    geometry[:, _TRANS:_TRANS + 3] = np.asarray(translations, dtype=float).reshape(n, 3)
    geometry[:, _MASS] = np.asarray(masses, dtype=float).reshape(n)
    geometry[:, _COM:_COM + 3] = np.asarray(coms, dtype=float).reshape(n, 3)
    geometry[:, _INERTIA:_INERTIA + 9] = np.asarray(inertias, dtype=float).reshape(n, 9)
    topology = np.column_stack([np.asarray(kinds), np.asarray(parents),
                                np.asarray(columns)]).astype(np.int64).reshape(n, 3)
    for k in range(n):
        if not -1 <= topology[k, 1] < k:
            raise ValueError(f'joint {k}: parent {topology[k, 1]} must be -1 or < {k}')
    return np.ascontiguousarray(geometry), np.ascontiguousarray(topology)


def workspace_size(n: int) -> int:
    """Return the length of the float64 scratch array the kernel needs for n joints."""
    return (n + 1) * _SCRATCH + 18


_SCRATCH = 9 + 3 + 6 * 7 + 1 + 3 + 9 + 9 + 3 + 1     # floats per storage row


def _split_rows(q, qd, qdd, geometry, topology, gravity, work, out):
    """Write ACC, CENT, COR, GRV, TOTAL of the states ``q[t]`` into ``out[0:5, t]``."""
    samples = q.shape[0]
    n = geometry.shape[0]
    m = n + 1                                   # storage index 0 is the fixed root
    at = 0
    rot = work[at:at + 9 * m].reshape((m, 3, 3))
    at += 9 * m
    pos = work[at:at + 3 * m].reshape((m, 3))
    at += 3 * m
    axis = work[at:at + 6 * m].reshape((m, 6))  # S_k = (angular, linear at the origin)
    at += 6 * m
    vel = work[at:at + 6 * m].reshape((m, 6))
    at += 6 * m
    acc_v = work[at:at + 6 * m].reshape((m, 6))  # velocity-product acceleration
    at += 6 * m
    acc_q = work[at:at + 6 * m].reshape((m, 6))  # acceleration of qdd alone
    at += 6 * m
    force_v = work[at:at + 6 * m].reshape((m, 6))
    at += 6 * m
    force_q = work[at:at + 6 * m].reshape((m, 6))
    at += 6 * m
    cent_f = work[at:at + 6 * m].reshape((m, 6))  # subtree sum of qd_j^2 S_j x* Ic_j S_j
    at += 6 * m
    c_mass = work[at:at + m]
    at += m
    c_first = work[at:at + 3 * m].reshape((m, 3))  # composite mass times centre of mass
    at += 3 * m
    c_rot = work[at:at + 9 * m].reshape((m, 3, 3))  # composite rotational inertia at origin
    at += 9 * m
    probe_w = work[at:at + 9 * m].reshape((m, 3, 3))  # path sum of qd_j^2 w_j w_j^T
    at += 9 * m
    probe_x = work[at:at + 3 * m].reshape((m, 3))  # ... of qd_j^2 w_j x u_j
    at += 3 * m
    probe_s = work[at:at + m]                   # ... of qd_j^2 |w_j|^2
    at += m
    local = work[at:at + 9].reshape((3, 3))
    world_inertia = work[at + 9:at + 18].reshape((3, 3))
    # the fixed root: identity placement, at rest; only row 0 is read before it is written
    for a in range(3):
        for b in range(3):
            rot[0, a, b] = 1.0 if a == b else 0.0
            probe_w[0, a, b] = 0.0
        pos[0, a] = 0.0
        probe_x[0, a] = 0.0
    for a in range(6):
        vel[0, a] = 0.0
        acc_v[0, a] = 0.0
        acc_q[0, a] = 0.0
    probe_s[0] = 0.0
    gx, gy, gz = -gravity[0], -gravity[1], -gravity[2]      # base acceleration -g
    for t in range(samples):
        # forward pass: placements, axes, velocities, accelerations, body forces
        for k in range(n):
            i = k + 1
            pi = topology[k, 1] + 1
            kind = topology[k, 0]
            col = topology[k, 2]
            qk = q[t, col]
            vk = qd[t, col]
            ak = qdd[t, col]
            row = geometry[k]
            if kind == 0:
                cq = np.cos(qk)
                sq = np.sin(qk)
                for a in range(3):
                    for b in range(3):
                        local[a, b] = (row[_ROT + 3 * a + b] + sq * row[_ROT_K + 3 * a + b]
                                       + (1.0 - cq) * row[_ROT_K2 + 3 * a + b])
            else:
                for a in range(3):
                    for b in range(3):
                        local[a, b] = row[_ROT + 3 * a + b]
            for a in range(3):
                for b in range(3):
                    rot[i, a, b] = (rot[pi, a, 0] * local[0, b] + rot[pi, a, 1] * local[1, b]
                                    + rot[pi, a, 2] * local[2, b])
            zx = rot[i, 0, 0] * row[0] + rot[i, 0, 1] * row[1] + rot[i, 0, 2] * row[2]
            zy = rot[i, 1, 0] * row[0] + rot[i, 1, 1] * row[1] + rot[i, 1, 2] * row[2]
            zz = rot[i, 2, 0] * row[0] + rot[i, 2, 1] * row[1] + rot[i, 2, 2] * row[2]
            for a in range(3):
                pos[i, a] = pos[pi, a] + (rot[pi, a, 0] * row[_TRANS] + rot[pi, a, 1]
                                          * row[_TRANS + 1] + rot[pi, a, 2] * row[_TRANS + 2])
            px, py, pz = pos[i, 0], pos[i, 1], pos[i, 2]
            if kind == 0:
                sw0, sw1, sw2 = zx, zy, zz
                su0 = py * zz - pz * zy
                su1 = pz * zx - px * zz
                su2 = px * zy - py * zx
            else:
                px += zx * qk
                py += zy * qk
                pz += zz * qk
                pos[i, 0], pos[i, 1], pos[i, 2] = px, py, pz
                sw0, sw1, sw2 = 0.0, 0.0, 0.0
                su0, su1, su2 = zx, zy, zz
            axis[i, 0], axis[i, 1], axis[i, 2] = sw0, sw1, sw2
            axis[i, 3], axis[i, 4], axis[i, 5] = su0, su1, su2
            # velocity and accelerations
            pw0, pw1, pw2 = vel[pi, 0], vel[pi, 1], vel[pi, 2]
            pu0, pu1, pu2 = vel[pi, 3], vel[pi, 4], vel[pi, 5]
            w0 = pw0 + sw0 * vk
            w1 = pw1 + sw1 * vk
            w2 = pw2 + sw2 * vk
            u0 = pu0 + su0 * vk
            u1 = pu1 + su1 * vk
            u2 = pu2 + su2 * vk
            vel[i, 0], vel[i, 1], vel[i, 2], vel[i, 3], vel[i, 4], vel[i, 5] = \
                w0, w1, w2, u0, u1, u2
            # V_parent x S_k qd_k (motion cross product)
            acc_v[i, 0] = acc_v[pi, 0] + (pw1 * sw2 - pw2 * sw1) * vk
            acc_v[i, 1] = acc_v[pi, 1] + (pw2 * sw0 - pw0 * sw2) * vk
            acc_v[i, 2] = acc_v[pi, 2] + (pw0 * sw1 - pw1 * sw0) * vk
            acc_v[i, 3] = acc_v[pi, 3] + (pw1 * su2 - pw2 * su1 + pu1 * sw2 - pu2 * sw1) * vk
            acc_v[i, 4] = acc_v[pi, 4] + (pw2 * su0 - pw0 * su2 + pu2 * sw0 - pu0 * sw2) * vk
            acc_v[i, 5] = acc_v[pi, 5] + (pw0 * su1 - pw1 * su0 + pu0 * sw1 - pu1 * sw0) * vk
            for a in range(3):
                acc_q[i, a] = acc_q[pi, a] + axis[i, a] * ak
                acc_q[i, 3 + a] = acc_q[pi, 3 + a] + axis[i, 3 + a] * ak
            # body inertia in world coordinates, at the origin
            mass = row[_MASS]
            cx = pos[i, 0] + (rot[i, 0, 0] * row[_COM] + rot[i, 0, 1] * row[_COM + 1]
                              + rot[i, 0, 2] * row[_COM + 2])
            cy = pos[i, 1] + (rot[i, 1, 0] * row[_COM] + rot[i, 1, 1] * row[_COM + 1]
                              + rot[i, 1, 2] * row[_COM + 2])
            cz = pos[i, 2] + (rot[i, 2, 0] * row[_COM] + rot[i, 2, 1] * row[_COM + 1]
                              + rot[i, 2, 2] * row[_COM + 2])
            for a in range(3):
                for b in range(3):
                    local[a, b] = (rot[i, a, 0] * row[_INERTIA + b] + rot[i, a, 1]
                                   * row[_INERTIA + 3 + b] + rot[i, a, 2] * row[_INERTIA + 6 + b])
            for a in range(3):
                for b in range(3):
                    world_inertia[a, b] = (local[a, 0] * rot[i, b, 0] + local[a, 1]
                                           * rot[i, b, 1] + local[a, 2] * rot[i, b, 2])
            cc = cx * cx + cy * cy + cz * cz
            world_inertia[0, 0] += mass * (cc - cx * cx)
            world_inertia[1, 1] += mass * (cc - cy * cy)
            world_inertia[2, 2] += mass * (cc - cz * cz)
            world_inertia[0, 1] -= mass * cx * cy
            world_inertia[1, 0] -= mass * cx * cy
            world_inertia[0, 2] -= mass * cx * cz
            world_inertia[2, 0] -= mass * cx * cz
            world_inertia[1, 2] -= mass * cy * cz
            world_inertia[2, 1] -= mass * cy * cz
            hx, hy, hz = mass * cx, mass * cy, mass * cz
            c_mass[i] = mass
            c_first[i, 0], c_first[i, 1], c_first[i, 2] = hx, hy, hz
            for a in range(3):
                for b in range(3):
                    c_rot[i, a, b] = world_inertia[a, b]
            # F = I A + V x* I V, with I (w, u) = (J w + h x u, m u - h x w)
            a0, a1, a2 = acc_v[i, 0], acc_v[i, 1], acc_v[i, 2]
            a3, a4, a5 = acc_v[i, 3], acc_v[i, 4], acc_v[i, 5]
            n0 = (world_inertia[0, 0] * w0 + world_inertia[0, 1] * w1
                  + world_inertia[0, 2] * w2 + hy * u2 - hz * u1)
            n1 = (world_inertia[1, 0] * w0 + world_inertia[1, 1] * w1
                  + world_inertia[1, 2] * w2 + hz * u0 - hx * u2)
            n2 = (world_inertia[2, 0] * w0 + world_inertia[2, 1] * w1
                  + world_inertia[2, 2] * w2 + hx * u1 - hy * u0)
            f0 = mass * u0 - (hy * w2 - hz * w1)
            f1 = mass * u1 - (hz * w0 - hx * w2)
            f2 = mass * u2 - (hx * w1 - hy * w0)
            force_v[i, 0] = (world_inertia[0, 0] * a0 + world_inertia[0, 1] * a1
                             + world_inertia[0, 2] * a2 + hy * a5 - hz * a4
                             + (w1 * n2 - w2 * n1) + (u1 * f2 - u2 * f1))
            force_v[i, 1] = (world_inertia[1, 0] * a0 + world_inertia[1, 1] * a1
                             + world_inertia[1, 2] * a2 + hz * a3 - hx * a5
                             + (w2 * n0 - w0 * n2) + (u2 * f0 - u0 * f2))
            force_v[i, 2] = (world_inertia[2, 0] * a0 + world_inertia[2, 1] * a1
                             + world_inertia[2, 2] * a2 + hx * a4 - hy * a3
                             + (w0 * n1 - w1 * n0) + (u0 * f1 - u1 * f0))
            force_v[i, 3] = mass * a3 - (hy * a2 - hz * a1) + (w1 * f2 - w2 * f1)
            force_v[i, 4] = mass * a4 - (hz * a0 - hx * a2) + (w2 * f0 - w0 * f2)
            force_v[i, 5] = mass * a5 - (hx * a1 - hy * a0) + (w0 * f1 - w1 * f0)
            b0, b1, b2 = acc_q[i, 0], acc_q[i, 1], acc_q[i, 2]
            b3, b4, b5 = acc_q[i, 3], acc_q[i, 4], acc_q[i, 5]
            force_q[i, 0] = (world_inertia[0, 0] * b0 + world_inertia[0, 1] * b1
                             + world_inertia[0, 2] * b2 + hy * b5 - hz * b4)
            force_q[i, 1] = (world_inertia[1, 0] * b0 + world_inertia[1, 1] * b1
                             + world_inertia[1, 2] * b2 + hz * b3 - hx * b5)
            force_q[i, 2] = (world_inertia[2, 0] * b0 + world_inertia[2, 1] * b1
                             + world_inertia[2, 2] * b2 + hx * b4 - hy * b3)
            force_q[i, 3] = mass * b3 - (hy * b2 - hz * b1)
            force_q[i, 4] = mass * b4 - (hz * b0 - hx * b2)
            force_q[i, 5] = mass * b5 - (hx * b1 - hy * b0)
            # prefix sums of the velocity probes along the path (inclusive of k)
            wk = vk * vk
            for a in range(3):
                for b in range(3):
                    probe_w[i, a, b] = probe_w[pi, a, b] + wk * axis[i, a] * axis[i, b]
            probe_x[i, 0] = probe_x[pi, 0] + wk * (sw1 * su2 - sw2 * su1)
            probe_x[i, 1] = probe_x[pi, 1] + wk * (sw2 * su0 - sw0 * su2)
            probe_x[i, 2] = probe_x[pi, 2] + wk * (sw0 * su1 - sw1 * su0)
            probe_s[i] = probe_s[pi] + wk * (sw0 * sw0 + sw1 * sw1 + sw2 * sw2)
            for a in range(6):
                cent_f[i, a] = 0.0
        # backward pass: composite inertias, subtree sums, projections on the axes
        for k in range(n - 1, -1, -1):
            i = k + 1
            pi = topology[k, 1] + 1
            col = topology[k, 2]
            vk = qd[t, col]
            wk = vk * vk
            mass = c_mass[i]
            hx, hy, hz = c_first[i, 0], c_first[i, 1], c_first[i, 2]
            sw0, sw1, sw2 = axis[i, 0], axis[i, 1], axis[i, 2]
            su0, su1, su2 = axis[i, 3], axis[i, 4], axis[i, 5]
            # own probe: qd_k^2 S_k x* (Ic_k S_k)
            n0 = (c_rot[i, 0, 0] * sw0 + c_rot[i, 0, 1] * sw1 + c_rot[i, 0, 2] * sw2
                  + hy * su2 - hz * su1)
            n1 = (c_rot[i, 1, 0] * sw0 + c_rot[i, 1, 1] * sw1 + c_rot[i, 1, 2] * sw2
                  + hz * su0 - hx * su2)
            n2 = (c_rot[i, 2, 0] * sw0 + c_rot[i, 2, 1] * sw1 + c_rot[i, 2, 2] * sw2
                  + hx * su1 - hy * su0)
            f0 = mass * su0 - (hy * sw2 - hz * sw1)
            f1 = mass * su1 - (hz * sw0 - hx * sw2)
            f2 = mass * su2 - (hx * sw1 - hy * sw0)
            cent_f[i, 0] += wk * ((sw1 * n2 - sw2 * n1) + (su1 * f2 - su2 * f1))
            cent_f[i, 1] += wk * ((sw2 * n0 - sw0 * n2) + (su2 * f0 - su0 * f2))
            cent_f[i, 2] += wk * ((sw0 * n1 - sw1 * n0) + (su0 * f1 - su1 * f0))
            cent_f[i, 3] += wk * (sw1 * f2 - sw2 * f1)
            cent_f[i, 4] += wk * (sw2 * f0 - sw0 * f2)
            cent_f[i, 5] += wk * (sw0 * f1 - sw1 * f0)
            # probes of the strict ancestors: sum_j qd_j^2 S_j x* (Ic_k S_j), from the sums
            # W, X = sum w x u, s = sum |w|^2:  angular vee(J W) + h x X, linear m X - h s + W h
            px0, px1, px2 = probe_x[pi, 0], probe_x[pi, 1], probe_x[pi, 2]
            ps = probe_s[pi]
            for a in range(3):
                for b in range(3):
                    local[a, b] = (c_rot[i, a, 0] * probe_w[pi, 0, b] + c_rot[i, a, 1]
                                   * probe_w[pi, 1, b] + c_rot[i, a, 2] * probe_w[pi, 2, b])
            g0 = local[2, 1] - local[1, 2] + (hy * px2 - hz * px1)
            g1 = local[0, 2] - local[2, 0] + (hz * px0 - hx * px2)
            g2 = local[1, 0] - local[0, 1] + (hx * px1 - hy * px0)
            g3 = mass * px0 - hx * ps + (probe_w[pi, 0, 0] * hx + probe_w[pi, 0, 1] * hy
                                         + probe_w[pi, 0, 2] * hz)
            g4 = mass * px1 - hy * ps + (probe_w[pi, 1, 0] * hx + probe_w[pi, 1, 1] * hy
                                         + probe_w[pi, 1, 2] * hz)
            g5 = mass * px2 - hz * ps + (probe_w[pi, 2, 0] * hx + probe_w[pi, 2, 1] * hy
                                         + probe_w[pi, 2, 2] * hz)
            cent = (sw0 * (cent_f[i, 0] + g0) + sw1 * (cent_f[i, 1] + g1)
                    + sw2 * (cent_f[i, 2] + g2) + su0 * (cent_f[i, 3] + g3)
                    + su1 * (cent_f[i, 4] + g4) + su2 * (cent_f[i, 5] + g5))
            velocity = 0.0
            inertial = 0.0
            for a in range(6):
                velocity += axis[i, a] * force_v[i, a]
                inertial += axis[i, a] * force_q[i, a]
            # gravity: Ic_k (0, -g) = (h x (-g), -m g)
            gravity_term = (sw0 * (hy * gz - hz * gy) + sw1 * (hz * gx - hx * gz)
                            + sw2 * (hx * gy - hy * gx)
                            + mass * (su0 * gx + su1 * gy + su2 * gz))
            out[0, t, col] = inertial
            out[1, t, col] = cent
            out[2, t, col] = velocity - cent
            out[3, t, col] = gravity_term
            out[4, t, col] = inertial + velocity + gravity_term
            # hand the subtree sums to the parent
            c_mass[pi] += mass
            for a in range(3):
                c_first[pi, a] += c_first[i, a]
                for b in range(3):
                    c_rot[pi, a, b] += c_rot[i, a, b]
            for a in range(6):
                force_v[pi, a] += force_v[i, a]
                force_q[pi, a] += force_q[i, a]
                cent_f[pi, a] += cent_f[i, a]


def _split_state(state, geometry, topology, gravity, work, out):
    """One sample: ``state`` (3, n) holds q, qd, qdd; ``out`` (5, n) receives the parts."""
    _split_rows(state[0:1], state[1:2], state[2:3], geometry, topology, gravity, work,
                out.reshape((5, 1, out.shape[1])))


if numba is not None:
    _split_rows = numba.njit(cache=True, nogil=True)(_split_rows)
    _split_state = numba.njit(cache=True, nogil=True)(_split_state)

#: True when the kernel runs compiled (numba); else it runs as plain Python, still exact.
COMPILED = numba is not None


def split_batch(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, geometry: np.ndarray,
                topology: np.ndarray, gravity: np.ndarray) -> np.ndarray:
    """
    Split states given as contiguous float64 arrays of shape (samples, n).

    Returns an array (5, samples, n): ACC, CENT, COR, GRV and TOTAL, in input column order.
    """
    out = np.empty((5,) + q.shape)
    _split_rows(q, qd, qdd, geometry, topology, gravity,
                np.empty(workspace_size(geometry.shape[0])), out)
    return out


def split_single_into(state: np.ndarray, geometry: np.ndarray, topology: np.ndarray,
                      gravity: np.ndarray, work: np.ndarray, out: np.ndarray) -> None:
    """
    Split one state (float64 (3, n): q, qd, qdd) into ``out`` (5, n), PARTS order.

    ``work`` is a float64 array of :func:`workspace_size` (n) values; reusing it and ``out``
    between calls spares the allocations (the node's path).
    """
    _split_state(state, geometry, topology, gravity, work, out)
