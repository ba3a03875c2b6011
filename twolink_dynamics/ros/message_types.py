"""Message classes from type names, without rosidl_runtime_py (not in the PyPI wheels)."""

import importlib


def message_class(type_name: str):
    """Return the class of ``pkg/msg/Name`` (or ``pkg/Name``), e.g. sensor_msgs/msg/JointState."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f'not a message type name: {type_name!r}')
    package, kind, name = parts
    try:
        module = importlib.import_module(f'{package}.{kind}')
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise ValueError(f'message type {type_name!r} is not installed') from None


def qos_to_yaml(profiles):
    """Offered QoS profiles (rclpy QoSProfile list) as the YAML text rosbag2 stores."""
    from ..bag.writer import qos_profiles_yaml
    texts = []
    for qos in profiles:
        texts.append(qos_profiles_yaml(
            reliability=_policy(qos.reliability), durability=_policy(qos.durability),
            history=_policy(qos.history), depth=int(qos.depth)))
    return '\n'.join(texts)


def _policy(value):
    return value.name.lower()
