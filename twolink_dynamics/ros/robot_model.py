"""
Which robot a node computes: the paper's arm from its parameters, or a URDF arm.

``robot_description_file`` (a path), ``robot_description`` (the URDF text, as
robot_state_publisher takes it) or ``robot_description_topic`` (a ``std_msgs/String`` topic,
transient local, as robot_state_publisher publishes it): at most one of them. None of them:
the paper's closed form from the robot parameters m1, m2, d1, a2, g, ...
"""

from typing import NamedTuple, Optional

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .params import declare_group, ParameterError, robot_params
from ..model.dynamics_model import DynamicsModel, PaperArmModel
from ..model.urdf_audit import audit_urdf
from ..model.urdf_model import RobotDescriptionError, UrdfChainModel

#: robot_state_publisher's robot_description: reliable, transient local, depth 1.
ROBOT_DESCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL)

PAPER_JOINT_NAMES = ('joint1', 'joint2')


class RobotChoice(NamedTuple):
    """What the parameters chose: a model now, or a topic to wait for, and the URDF options."""

    model: Optional[DynamicsModel]
    description_topic: str
    joint_names: Optional[list]
    locked_positions: Optional[list]
    gravity: Optional[list]
    allow_nonphysical: bool


def declare_robot_choice(node) -> RobotChoice:
    """Declare the robot parameters and build the model they name (or say which topic)."""
    values = declare_group(node, 'robot_model')
    path, text, topic = (values[name] for name in (
        'robot_description_file', 'robot_description', 'robot_description_topic'))
    given = [name for name, value in (('robot_description_file', path),
                                      ('robot_description', text),
                                      ('robot_description_topic', topic)) if value]
    if len(given) > 1:
        raise ParameterError(f'set at most one of robot_description_file, robot_description '
                             f'and robot_description_topic, got {", ".join(given)}')
    joint_names, locked, gravity = (values[name] for name in (
        'joint_names', 'locked_positions', 'gravity'))
    allow = values['allow_nonphysical_inertia']
    robot = robot_params(node, values, audit=not given, allow=allow)
    joint_names = None if joint_names is None else list(joint_names)
    locked = None if locked is None else list(locked)
    gravity = None if gravity is None else list(gravity)
    choice = RobotChoice(None, topic, joint_names, locked, gravity, allow)
    if topic:
        return choice
    if path or text:
        return choice._replace(model=urdf_model(
            node, choice, text if text else None, path if path else None))
    names = PAPER_JOINT_NAMES if joint_names is None else tuple(joint_names)
    for name, value in (('locked_positions', locked), ('gravity', gravity)):
        if value is not None:
            raise ParameterError(f'parameter {name!r} is for a URDF robot; the paper arm '
                                 'takes g and its robot parameters')
    try:
        return choice._replace(model=PaperArmModel(robot, names))
    except ValueError as exc:
        raise ParameterError(f"parameter 'joint_names': {exc}") from None


def urdf_model(node, choice: RobotChoice, text: Optional[str] = None,
               path: Optional[str] = None) -> UrdfChainModel:
    """Build and audit the URDF model; ParameterError (one line) when it cannot be used."""
    try:
        if path is not None:
            model = UrdfChainModel.from_urdf_file(path, choice.joint_names,
                                                  choice.locked_positions, choice.gravity)
            with open(path, 'r', encoding='utf-8') as stream:
                text = stream.read()
        else:
            model = UrdfChainModel.from_urdf_string(
                text, choice.joint_names, choice.locked_positions, choice.gravity,
                source=f'robot_description ({choice.description_topic or "parameter"})')
    except RobotDescriptionError as exc:
        raise ParameterError(str(exc)) from None
    audit = audit_urdf(text)
    if not audit.ok:
        findings = '; '.join(audit.findings)
        if not choice.allow_nonphysical:
            raise ParameterError(f'the URDF describes no physical body: {findings} (set '
                                 'allow_nonphysical_inertia:=true to use it anyway)')
        node.get_logger().warning(f'the URDF describes no physical body: {findings}; using '
                                  'it because allow_nonphysical_inertia is true')
    return model
