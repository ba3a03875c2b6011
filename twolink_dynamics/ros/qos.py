"""QoS profiles of the package's topics."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Depth of every setpoint and feedforward queue: 2 s at 1 kHz, far more than a 100 ms stall.
STREAM_DEPTH = 2000

#: Reliable, volatile, keep-last STREAM_DEPTH: for joint_setpoints and feedforward_effort*.
STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=STREAM_DEPTH,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: /diagnostics as diagnostic_aggregator expects it (reliable, depth 10).
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
