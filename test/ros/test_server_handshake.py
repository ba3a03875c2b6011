"""ServerHandshake: it re-sends its probe until a server answers, then it is done."""

import pytest
from rcl_interfaces.srv import GetParameters
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from twolink_dynamics.ros.server_handshake import ServerHandshake


@pytest.mark.ros
def test_the_handshake_resends_until_a_probe_is_answered(ros_graph):
    """The server holds its first answer until a second probe comes (a dropped response)."""
    second_probe = Future()
    probes = []

    async def answer(request, response):
        probes.append(request)
        if len(probes) == 1:
            await second_probe
        else:
            second_probe.set_result(True)
        return response

    server = ros_graph.add(Node, 'slow_server', start_parameter_services=False)
    server.create_service(GetParameters, '/slow_server/get_parameters', answer,
                          callback_group=ReentrantCallbackGroup())
    client = ros_graph.add(Node, 'probe_client')
    handshake = ServerHandshake(client, ['slow_server', 'absent_server'], resend_period=0.2)
    assert handshake.missing() == ['absent_server', 'slow_server']
    assert ros_graph.spin_until(
        lambda: not handshake.done() and handshake.missing() == ['absent_server'], 30.0)
    assert len(probes) >= 2
