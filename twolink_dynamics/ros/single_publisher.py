"""One publisher per input stream: two interleaved streams are no trajectory."""

from typing import Callable, Optional

from rclpy.node import Node
from rclpy.subscription import Subscription

from .robot_model import publisher_names


class SinglePublisherGuard:
    """
    Whether ``subscription`` has one publisher, logged when that changes.

    Entering a conflict logs one ``[multiple_publishers]`` error that names the publishers and
    what the node does meanwhile (``consequence``), then calls ``on_conflict``; one publisher
    left logs a warning (``resumed`` says what happens next) and calls ``on_resolved``.
    """

    def __init__(self, node: Node, subscription: Subscription, consequence: str,
                 resumed: str = '', on_conflict: Optional[Callable[[], None]] = None,
                 on_resolved: Optional[Callable[[], None]] = None):
        self.node, self.subscription = node, subscription
        self.consequence, self.resumed = consequence, resumed
        self.on_conflict, self.on_resolved = on_conflict, on_resolved
        self.conflict = False

    def publisher_names(self) -> list[str]:
        """Return the nodes that publish the input, as sorted 'ns/name' strings."""
        return publisher_names(self.node, self.subscription.topic_name)

    def check(self) -> bool:
        """Tell whether the input has one publisher (or none); enter or leave the conflict."""
        count = self.subscription.get_publisher_count()
        topic = self.subscription.topic_name
        if count > 1 and not self.conflict:
            self.node.get_logger().error(
                f'[multiple_publishers] {topic} has {count} publishers '
                f'({", ".join(self.publisher_names())}): {self.consequence}')
            if self.on_conflict is not None:
                self.on_conflict()
        elif count <= 1 and self.conflict:
            self.node.get_logger().warning(f'{topic} has one publisher again{self.resumed}')
            if self.on_resolved is not None:
                self.on_resolved()
        self.conflict = count > 1
        return not self.conflict
