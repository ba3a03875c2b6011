"""
Know that a node's service servers have discovered us before calling them.

``Client.service_is_ready`` says the client has discovered the server, not the reverse.
A Fast DDS server that has not yet matched the client's response reader waits
``max_blocking_time`` (100 ms), logs "client will not receive response" and drops the
answer: a ``start_motion`` that started the motion but never answered. Discovery takes
seconds here, so that window is real.

:class:`ServerHandshake` calls each node's ``get_parameters`` (harmless, and every rclpy
node has it), re-sending until one answer arrives. Create it after the other clients of
the same node: Fast DDS announces a participant's readers in creation order on one reliable
builtin writer, so a server that has answered the probe has matched the readers before it.
"""

import time

from rcl_interfaces.srv import GetParameters

RESEND_PERIOD = 1.0


class ServerHandshake:
    """Probe ``/<node>/get_parameters`` of each node until each has answered once."""

    def __init__(self, node, node_names, resend_period=RESEND_PERIOD):
        self.clients = {name: node.create_client(GetParameters, f'/{name}/get_parameters')
                        for name in node_names}
        self.resend_period = resend_period
        self.pending = {}           # node name -> (future, monotonic time sent)
        self.answered = set()

    def done(self):
        """Poll (inside a spin loop): True once every node has answered a probe."""
        now = time.monotonic()
        for name, client in self.clients.items():
            if name in self.answered or not client.service_is_ready():
                continue
            future, sent = self.pending.get(name, (None, None))
            if future is not None and future.done():
                self.answered.add(name)
            elif future is None or now - sent > self.resend_period:
                if future is not None:
                    client.remove_pending_request(future)
                self.pending[name] = (client.call_async(GetParameters.Request()), now)
        return len(self.answered) == len(self.clients)

    def missing(self):
        """Return the nodes that have not answered yet (for an error message)."""
        return sorted(set(self.clients) - self.answered)
