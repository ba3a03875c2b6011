"""
Test-only reference: a Pinocchio model of the paper's arm (Fig. 1), for the tests and bench/.

It is built from the Denavit-Hartenberg frames (2.1)/(2.2), not from the closed form under
test: RZ at the origin, RZ at frame 1. test_model_torque_split checks its frames against its
own A01 A12 chain.
"""

import numpy as np
import pinocchio as pin

#: Rotation of frame 1 in frame 0 at q1 = 0: A01(0) of (2.1) (alpha1 = -90 deg).
A01_HOME_ROTATION = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def pinocchio_model(params):
    """Rigid-body model of ``params`` (a RobotParams), tip payload included, gravity +z0."""
    model = pin.Model()
    joint1 = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), 'joint1')
    # Frame 1 of (2.1) at q1 = 0: origin (0, 0, d1) in frame 0.
    frame1 = pin.SE3(A01_HOME_ROTATION, np.array([0.0, 0.0, params.d1]))
    joint2 = model.addJoint(joint1, pin.JointModelRZ(), frame1, 'joint2')
    # Link 1: COM on z0 at d1/2, axial moment i1 about z0 (physically valid perpendiculars).
    perpendicular1 = params.i1 / 2.0 + params.m1 * params.d1 ** 2 / 12.0
    model.appendBodyToJoint(
        joint1,
        pin.Inertia(params.m1, np.array([0.0, 0.0, params.d1 / 2.0]),
                    np.diag([perpendicular1, perpendicular1, params.i1])),
        pin.SE3.Identity())
    # Link 2: thin uniform rod along x of the joint-2 frame, from the joint to the tip.
    rod = params.m2 * params.a2 ** 2 / 12.0
    model.appendBodyToJoint(
        joint2,
        pin.Inertia(params.m2, np.array([params.a2 / 2.0, 0.0, 0.0]), np.diag([0.0, rod, rod])),
        pin.SE3.Identity())
    if params.payload_mass > 0.0:
        # Payload: a point mass at the payload offset from the tip (a2 along x of the frame).
        model.appendBodyToJoint(
            joint2,
            pin.Inertia(params.payload_mass,
                        np.array([params.a2 + params.payload_offset_x,
                                  params.payload_offset_y, 0.0]), np.zeros((3, 3))),
            pin.SE3.Identity())
    model.gravity.linear = np.array([0.0, 0.0, params.g])      # z0 points down
    return model
