"""
Starting the package's nodes as separate processes and always ending them.

This stands in for ``ros2 launch``, which the PyPI ROS 2 wheels do not ship: each node runs
as ``python -m twolink_dynamics.nodes.<node>`` with ordinary ``--ros-args``.
"""

import os
import signal
import subprocess
import sys
import time


def isolated_env(domain_id=None, base=None):
    """Environment for a graph of its own: ROS_DOMAIN_ID and localhost-only discovery."""
    env = dict(os.environ if base is None else base)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(int(domain_id))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    package_root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env['PYTHONPATH'] = os.pathsep.join(
        [package_root] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    env['PYTHONUNBUFFERED'] = '1'
    return env


class NodeProcess:
    """One node in its own process group; ``stop()`` ends it (SIGINT, then SIGKILL)."""

    def __init__(self, module, ros_args=(), env=None, log_path=None, name=None):
        self.name = name or module.rsplit('.', 1)[-1]
        self.command = [sys.executable, '-m', module, '--ros-args', *ros_args]
        self._log = open(log_path, 'wb') if log_path else subprocess.DEVNULL
        self.log_path = log_path
        self.process = subprocess.Popen(
            self.command, env=env, stdout=self._log, stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def pid(self):
        return self.process.pid

    def poll(self):
        return self.process.poll()

    def wait(self, timeout=None):
        return self.process.wait(timeout)

    def send_signal(self, sig):
        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout=10.0):
        """End the process: SIGINT, then SIGTERM, then SIGKILL; return its exit code."""
        for sig, grace in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0),
                           (signal.SIGKILL, 5.0)):
            if self.process.poll() is not None:
                break
            self.send_signal(sig)
            try:
                self.process.wait(grace)
            except subprocess.TimeoutExpired:
                continue
        if self._log is not subprocess.DEVNULL:
            self._log.close()
            self._log = subprocess.DEVNULL
        return self.process.poll()

    def output(self):
        """Return what the process has written so far (its log file), as text."""
        if not self.log_path or not os.path.exists(self.log_path):
            return ''
        with open(self.log_path, 'rb') as stream:
            return stream.read().decode('utf-8', 'replace')


class ProcessGroup:
    """Context manager that stops every process started through it, even on errors."""

    def __init__(self, env=None, log_dir=None):
        self.env = env
        self.log_dir = log_dir
        self.processes = []

    def start(self, module, ros_args=(), name=None):
        name = name or module.rsplit('.', 1)[-1]
        log_path = None
        if self.log_dir:
            os.makedirs(self.log_dir, exist_ok=True)
            log_path = os.path.join(self.log_dir, f'{name}-{len(self.processes)}.log')
        process = NodeProcess(module, ros_args, self.env, log_path, name)
        self.processes.append(process)
        return process

    def stop_all(self):
        codes = {}
        for process in reversed(self.processes):
            codes[process.name] = process.stop()
        return codes

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop_all()
        return False


def wait_until(predicate, timeout, spin_once=None, period=0.05):
    """Call ``spin_once`` (or sleep) until ``predicate()`` is true or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() > deadline:
            return False
        if spin_once is not None:
            spin_once(period)
        else:
            time.sleep(period)
