"""
Which robot a node computes: the paper's arm from its parameters, or a URDF arm.

``robot_description_file`` (a path), ``robot_description`` (the URDF text, as
robot_state_publisher takes it) or ``robot_description_topic`` (a ``std_msgs/String`` topic,
transient local, as robot_state_publisher publishes it): at most one of them. None of them:
the paper's closed form from the robot parameters m1, m2, d1, a2, g, ...
"""

from typing import Callable, NamedTuple, Optional, TYPE_CHECKING

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from .params import declare_group, ParameterError, robot_params
from ..model.dynamics_model import DynamicsModel, PaperArmModel

if TYPE_CHECKING:
    from ..model.urdf_model import UrdfChainModel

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
               path: Optional[str] = None) -> 'UrdfChainModel':
    """Build and audit the URDF model; ParameterError (one line) when it cannot be used."""
    # Pinocchio and the numba-compiled split load only for a URDF arm (about 1 s).
    from ..model.urdf_audit import audit_urdf
    from ..model.urdf_model import RobotDescriptionError, UrdfChainModel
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


class RobotModelSource:
    """
    The model a node computes with: from its parameters, or the first usable URDF on a topic.

    The topic is ``robot_description_topic``. An unusable URDF is logged and kept in ``error``
    (the node reports it on /diagnostics); a later different URDF is ignored with a warning.
    """

    def __init__(self, node):
        self.node = node
        self.choice = declare_robot_choice(node)
        self.error = ''
        self.subscription = None
        #: The URDF text last received on the topic (while ``on_model`` runs: the one it gets).
        self.received_text = None
        self._text = None
        self._on_model = None

    def start(self, on_model: Callable[[DynamicsModel], None]):
        """Call ``on_model(model)`` now, or once a usable URDF arrives on the topic."""
        self._on_model = on_model
        if self.choice.model is not None:
            on_model(self.choice.model)
            return
        self.subscription = self.node.create_subscription(
            String, self.choice.description_topic, self._on_description, ROBOT_DESCRIPTION_QOS)
        self.node.get_logger().info(f'waiting for the URDF on {self.subscription.topic_name}')

    def _on_description(self, msg: String):
        if self._text is not None:
            if msg.data != self._text:
                self.node.get_logger().warning(
                    'a new robot_description arrived; it is not used: restart the node to '
                    'compute with it')
            return
        self.received_text = msg.data
        try:
            self._on_model(urdf_model(self.node, self.choice, text=msg.data))
        except ParameterError as exc:
            self.error = str(exc)
            self.node.get_logger().error(f'[robot_description] {exc}')
            return
        self._text = msg.data
        self.error = ''

    def waiting_text(self) -> str:
        """Say what the node waits for while it has no model (and why the last URDF failed)."""
        return (f'waiting for the URDF on {self.subscription.topic_name}'
                + (f': {self.error}' if self.error else ''))


def other_publishers(node, topic: str):
    """
    Return the nodes other than ``node`` that publish ``topic``, as 'ns/name' strings.

    A second node of the same name (two dynamics_node processes) is listed: only one entry
    of this node's own name is left out.
    """
    names = publisher_names(node, topic)
    if node.get_fully_qualified_name() in names:
        names.remove(node.get_fully_qualified_name())
    return names


def publisher_names(node, topic: str):
    """Return the nodes that publish ``topic`` as sorted 'ns/name' strings."""
    infos = node.get_publishers_info_by_topic(topic)
    return sorted(f'{i.node_namespace.rstrip("/")}/{i.node_name}' for i in infos)
