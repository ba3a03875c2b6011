"""Steps every benchmark peer and driver repeats: start gates, ending, reading results."""

import contextlib
import importlib.metadata
import json
import os
import platform
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions


def wait_to_start(publishers, subscribers, go_file, timeout):
    """Wait until every publisher has ``subscribers`` matched and ``go_file`` (if any) exists."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if all(p.get_subscription_count() >= subscribers for p in publishers) \
                and (not go_file or os.path.exists(go_file)):
            return True
        time.sleep(0.01)
    return False


def finish(process, timeout, then=None, then_timeout=5.0):
    """Wait up to ``timeout`` s for ``process``, then up to ``then_timeout`` s for ``then``."""
    try:
        process.wait(timeout)
    except Exception:                            # noqa: B902 - the group stops it after
        pass
    if then is not None:
        deadline = time.monotonic() + then_timeout
        while then.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)


def read_result(path, result):
    """Merge the JSON a peer wrote into ``result``; ``sent`` is 0 if it wrote none."""
    try:
        with open(path) as stream:
            result.update(json.load(stream))
    except (OSError, ValueError):
        result['sent'] = 0
    return result


def write_result(path, result):
    """Write a peer's ``result`` as JSON for :func:`read_result`; nothing if ``path`` is ''."""
    if path:
        with open(path, 'w') as stream:
            json.dump(result, stream)


def machine_note(packages=('rclpy',)):
    """Return one line about the machine, the Python and the given packages' versions."""
    cpu = 'unknown CPU'
    try:
        with open('/proc/cpuinfo') as stream:
            cpu = next((line.split(':', 1)[1].strip() for line in stream
                        if line.startswith('model name')), cpu)
    except OSError:
        pass
    versions = []
    for name in packages:
        try:
            versions.append(f'{name} {importlib.metadata.version(name)}')
        except importlib.metadata.PackageNotFoundError:
            pass
    rmw = os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp (default)')
    return (f'{os.cpu_count()} cores shared with other work ({cpu}), {platform.machine()}; '
            f'Python {platform.python_version()}; {", ".join(versions)}; RMW {rmw}')


@contextlib.contextmanager
def probe_on_domain(domain_id, make_probe):
    """
    Yield ``(probe, executor)``: ``make_probe(context)`` on an rclpy context of its own.

    The context is on ``domain_id``, without rclpy's signal handlers (the driver stops its
    processes itself); node, executor and context always end.
    """
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    executor = SingleThreadedExecutor(context=context)
    probe = None
    try:
        probe = make_probe(context)
        executor.add_node(probe)
        yield probe, executor
    finally:
        executor.shutdown()
        if probe is not None:
            probe.destroy_node()
        context.try_shutdown()
