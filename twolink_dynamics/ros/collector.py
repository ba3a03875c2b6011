"""A node that subscribes to the package's topics and keeps every message it receives."""

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from .qos import DIAGNOSTICS_QOS, STREAM_QOS
from ..interface import (
    DIAGNOSTICS_TOPIC, PART_TOPICS, SETPOINT_TOPIC, SETPOINT_TRAJECTORY_TOPIC)

#: Every topic of one run and its message type.
RUN_TOPICS = {
    SETPOINT_TOPIC: JointState,
    SETPOINT_TRAJECTORY_TOPIC: JointTrajectory,
    **{topic: JointState for topic in PART_TOPICS.values()},
    DIAGNOSTICS_TOPIC: DiagnosticArray,
}


class Collector(Node):
    """Stores the messages of ``topics`` in arrival order, per topic (``qos`` overrides)."""

    def __init__(self, topics=None, name='twolink_collector', context=None, qos=None):
        super().__init__(name, context=context)
        topics = dict(RUN_TOPICS if topics is None else topics)
        self.messages = {topic: [] for topic in topics}
        self.subscriptions_by_topic = {}
        for topic, msg_type in topics.items():
            profile = DIAGNOSTICS_QOS if topic == DIAGNOSTICS_TOPIC else (qos or STREAM_QOS)
            self.subscriptions_by_topic[topic] = self.create_subscription(
                msg_type, topic, self._keeper(topic), profile)

    def _keeper(self, topic):
        store = self.messages[topic]
        return store.append

    def count(self, topic):
        return len(self.messages[topic])

    def publishers_matched(self, topics, count=1):
        """Tell whether each of ``topics`` has ``count`` publishers matched to our subscription."""
        return all(self.subscriptions_by_topic[t].get_publisher_count() >= count
                   for t in topics)

    def clear(self):
        for store in self.messages.values():
            store.clear()
