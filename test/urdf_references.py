"""
Test-only references for URDF arms: example-robot-data's robots and MuJoCo's URDF import.

MuJoCo is an engine no one here wrote: it reads the same URDF with its own parser, and
``mj_inverse`` gives TOTAL (and GRV with qvel = qacc = 0), ``mj_fullM`` the mass matrix.
Meshes, visuals, collisions and mimic tags are stripped; the compiler keeps the URDF's
inertias (no inertia from geometry, no fusing of static bodies); damping, armature, friction
and constraints are off, so nothing but the rigid bodies acts.
"""

import importlib.metadata
import os

import mujoco
import numpy as np
from twolink_dynamics.sim.mujoco_model import mujoco_urdf

ROBOTS_DIR = str(importlib.metadata.distribution('example-robot-data').locate_file(
    'cmeel.prefix/share/example-robot-data/robots'))


def robot_path(relative):
    """Return the path of a URDF of example-robot-data, e.g. 'ur_description/urdf/ur5.urdf'."""
    return os.path.join(ROBOTS_DIR, relative)


class MujocoReference:
    """MuJoCo's model of a URDF, evaluated joint by joint name."""

    def __init__(self, urdf_text, gravity=(0.0, 0.0, -9.81)):
        self.model = mujoco.MjModel.from_xml_string(mujoco_urdf(urdf_text))
        self.model.dof_damping[:] = 0.0
        self.model.dof_armature[:] = 0.0
        self.model.dof_frictionloss[:] = 0.0
        self.model.jnt_stiffness[:] = 0.0
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        self.model.opt.gravity[:] = gravity
        self.data = mujoco.MjData(self.model)

    def _joint(self, name):
        jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert jid >= 0, f'MuJoCo has no joint {name!r}'
        return self.model.jnt_qposadr[jid], self.model.jnt_dofadr[jid]

    def evaluate(self, names, q, qd, qdd, fixed_positions=None):
        """Return (TOTAL, GRV, M qdd) of one state on the joints ``names``."""
        addresses = [self._joint(name) for name in names]
        data = self.data
        data.qpos[:] = 0.0
        for name, value in (fixed_positions or {}).items():
            data.qpos[self._joint(name)[0]] = value
        for (qadr, _), value in zip(addresses, q):
            data.qpos[qadr] = value
        dofs = [dadr for _, dadr in addresses]
        data.qvel[:] = 0.0
        data.qacc[:] = 0.0
        mujoco.mj_inverse(self.model, data)
        gravity = data.qfrc_inverse[dofs].copy()
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, data, full)
        inertial = full[np.ix_(dofs, dofs)] @ np.asarray(qdd)
        data.qvel[dofs] = qd
        data.qacc[dofs] = qdd
        mujoco.mj_inverse(self.model, data)
        return data.qfrc_inverse[dofs].copy(), gravity, inertial
