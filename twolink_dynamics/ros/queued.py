"""Taking the messages already queued in a subscription, the way the executor takes them."""

from rclpy.exceptions import InvalidHandle


def take_queued(subscription):
    """
    Return the next queued message of ``subscription`` as ``(msg, info)``, or None.

    None when the queue is empty or the subscription was destroyed. This is the call the
    executor makes per message; a callback that takes what is already queued saves the
    executor's per-message overhead at high rates.
    """
    try:
        with subscription.handle:
            return subscription.handle.take_message(subscription.msg_type, subscription.raw)
    except InvalidHandle:
        return None


def handle_queued(subscription, handler, limit):
    """
    Call ``handler(msg, info)`` on the messages already queued in ``subscription``, in order.

    At most ``limit`` of them; the rest wait for the next callback.
    """
    for _ in range(limit):
        taken = take_queued(subscription)
        if taken is None:
            return
        handler(*taken)
