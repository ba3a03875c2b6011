"""
bag_player: replays a rosbag2 bag's topics with the recorded timing, as ``ros2 bag play``.

Messages are published as the serialized bytes stored in the bag, so nothing is decoded and
any message type that is installed can be replayed. Publishers use the recorded QoS.
"""

import time

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock

from ..bag.reader import BagReader
from ..bag.typestore import BagError
from ..ros.message_types import message_class
from ..ros.node_main import run_node
from ..ros.params import declare_parameters, ParameterError
from ..ros.qos import STREAM_DEPTH
from ..ros.stamps import ns_to_time


def recorded_qos(profiles):
    """Choose a publisher QoS from recorded offered profiles (reliable unless none are)."""
    def policy(profile, key):
        value = profile.get(key) if isinstance(profile, dict) else getattr(profile, key, None)
        return str(getattr(value, 'name', value)).lower()
    profiles = list(profiles or [])
    best_effort = bool(profiles) and all(policy(p, 'reliability') == 'best_effort'
                                         for p in profiles)
    latched = bool(profiles) and all(policy(p, 'durability') == 'transient_local'
                                     for p in profiles)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


class BagPlayer(Node):
    """Publishes the bag's messages at recorded time / rate, from ``start_offset``."""

    NODE_NAME = 'bag_player'

    def __init__(self):
        super().__init__(self.NODE_NAME)
        self.params = declare_parameters(self)
        self.executor_kind = self.params.executor
        wanted = self.params.topics
        try:
            self.reader = BagReader(self.params.bag)
        except BagError as exc:
            raise ParameterError(f"parameter 'bag': {exc}") from None
        wanted = [t for t in wanted if t]
        bag_topics = dict(self.reader.topics)
        names = {n.lstrip('/'): n for n in bag_topics}
        if wanted:
            missing = [t for t in wanted if t.lstrip('/') not in names]
            if missing:
                raise ParameterError(f"parameter 'topics': {missing} not in the bag; it holds "
                                     f'{sorted(bag_topics)}')
            chosen = [names[t.lstrip('/')] for t in wanted]
        else:
            chosen = sorted(bag_topics)
        self.publishers_by_topic = {}
        for topic in chosen:
            info = bag_topics[topic]
            try:
                msg_class = message_class(info.msgtype)
            except ValueError as exc:
                raise ParameterError(f'cannot play {topic}: {exc}') from None
            self.publishers_by_topic[topic] = self.create_publisher(
                msg_class, topic, recorded_qos(info.offered_qos_profiles))
        self.clock_publisher = (self.create_publisher(Clock, '/clock', 10)
                                if self.params.clock else None)
        self.published = dict.fromkeys(chosen, 0)
        self.done = Future()
        self.exit_code = 0
        self._wait_start = time.monotonic()
        self.timer = self.create_timer(0.01, self.wait_then_play)
        self.get_logger().info(
            f'playing {chosen} from {self.params.bag} at rate {self.params.rate}')

    def wait_then_play(self):
        ready = all(p.get_subscription_count() >= self.params.wait_for_subscribers
                    for p in self.publishers_by_topic.values())
        if not ready:
            if time.monotonic() - self._wait_start > self.params.subscriber_timeout:
                self.get_logger().error('timed out waiting for subscribers')
                self.exit_code = 1
                self.done.set_result(False)
            return
        self.timer.cancel()
        try:
            while True:
                self.play_once()
                if not self.params.loop:
                    break
        except BagError as exc:
            self.get_logger().error(f'playback stopped: {exc}')
            self.exit_code = 1
        for publisher in self.publishers_by_topic.values():
            publisher.wait_for_all_acked()
        self.get_logger().info(f'published {self.published}')
        self.done.set_result(True)

    def play_once(self):
        """Publish every chosen message once, sleeping to the recorded timing."""
        first_ns = self.reader.start_ns + int(self.params.start_offset * 1e9)
        started = time.monotonic()
        for topic, _type, stamp_ns, raw in self.reader.raw_messages(
                list(self.publishers_by_topic)):
            if stamp_ns < first_ns:
                continue
            due = started + (stamp_ns - first_ns) * 1e-9 / self.params.rate
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            if self.clock_publisher is not None:
                self.clock_publisher.publish(Clock(clock=ns_to_time(stamp_ns)))
            self.publishers_by_topic[topic].publish(raw)
            self.published[topic] += 1

    def close(self):
        self.reader.close()


def main(args=None):
    return run_node(BagPlayer, args)


if __name__ == '__main__':
    raise SystemExit(main())
