"""
Starting the package's nodes as separate processes and always ending them.

This stands in for ``ros2 launch``, which the PyPI ROS 2 wheels do not ship: each node runs
as ``python -m twolink_dynamics.nodes.<node>`` with ordinary ``--ros-args``.  Tools and
tests start graphs through :class:`twolink_dynamics.ros.graph.NodeGraph`, which builds those
arguments from parameter dicts and runs its processes in a :class:`ProcessGroup`.

Clean ends (docs/reliability.md): every child runs in its own session and process group
(so a terminal's Ctrl-C reaches only the tool, which then stops its children in order), and
on Linux with a parent-death signal: ``prctl(PR_SET_PDEATHSIG, SIGTERM)`` in the child
before ``exec``, followed by a check that the parent is still the process that forked it.
A tool that is SIGKILLed therefore still ends every node it started.  A tool that runs its
processes inside :func:`stop_on_signals` turns SIGINT, SIGTERM and SIGHUP into
:class:`Interrupted`, so ``with ProcessGroup(...)`` stops every child before the tool exits.
"""

import contextlib
import ctypes
import os
import signal
import subprocess
import sys
import threading
import time

#: The signals :func:`stop_on_signals` turns into :class:`Interrupted`.
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

#: The signal a child gets when the thread that started it ends (the tool died).
PARENT_DEATH_SIGNAL = signal.SIGTERM

_PR_SET_PDEATHSIG = 1


class Interrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP arrived under :func:`stop_on_signals`."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)

    @property
    def name(self):
        """Return the signal's name, e.g. ``SIGTERM``."""
        return signal.Signals(self.signum).name

    @property
    def exit_code(self):
        """Return the shell's exit status for the signal: 128 + its number (130 for SIGINT)."""
        return 128 + self.signum


class _SignalState:
    """What :func:`stop_on_signals` has seen: the first signal raises, the others are noted."""

    def __init__(self):
        self.raised = False
        self.pending = None
        self.holding = 0

    def handle(self, signum, _frame):
        if self.raised or self.pending is not None:
            return  # already stopping: a second Ctrl-C must not cut the cleanup short
        if self.holding:
            self.pending = signum
            return
        self.raised = True
        raise Interrupted(signum)

    def release(self):
        self.holding -= 1
        if self.holding == 0 and self.pending is not None and not self.raised:
            signum, self.pending = self.pending, None
            self.raised = True
            raise Interrupted(signum)


_SIGNALS = _SignalState()


@contextlib.contextmanager
def stop_on_signals(signals=STOP_SIGNALS):
    """
    Turn ``signals`` into :class:`Interrupted` (a KeyboardInterrupt) while the block runs.

    Only the first signal raises; later ones are ignored, so the ``with ProcessGroup``
    cleanup that the exception runs is not cut short by a second Ctrl-C.  Outside the main
    thread (where Python cannot set handlers) this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _SIGNALS.__init__()
    previous = {sig: signal.signal(sig, _SIGNALS.handle) for sig in signals}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def holding_signals():
    """Defer :class:`Interrupted` until the block is done (starting or stopping processes)."""
    _SIGNALS.holding += 1
    try:
        yield
    finally:
        _SIGNALS.release()


def _load_prctl():
    if not sys.platform.startswith('linux'):
        return None
    try:
        prctl = ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    prctl.argtypes = [ctypes.c_int, ctypes.c_ulong, ctypes.c_ulong, ctypes.c_ulong,
                      ctypes.c_ulong]
    prctl.restype = ctypes.c_int
    return prctl


_PRCTL = _load_prctl()


def parent_death_preexec(sig=PARENT_DEATH_SIGNAL):
    """
    Return a ``preexec_fn`` that makes the child get ``sig`` when its parent dies (Linux).

    The signal is bound to the thread that calls ``Popen`` (start processes from the thread
    that lives as long as they should).  Right after ``prctl`` the child checks that its
    parent is still the process that forked it: if the parent died in between, the child
    exits at once instead of running unowned.  ``None`` where ``prctl`` is not available.
    """
    if _PRCTL is None:
        return None
    prctl, parent = _PRCTL, os.getpid()

    def preexec():
        if prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
            raise OSError(ctypes.get_errno(), 'prctl(PR_SET_PDEATHSIG) failed')
        if os.getppid() != parent:
            os._exit(128 + int(sig))
    return preexec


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
    """
    One node in its own session and process group; ``stop()`` ends it.

    The child gets SIGTERM when the starting thread dies (see :func:`parent_death_preexec`).
    """

    #: How many node processes this Python process has started (the test suite reports it).
    started = 0

    def __init__(self, module, ros_args=(), env=None, log_path=None, name=None):
        self.name = name or module.rsplit('.', 1)[-1]
        NodeProcess.started += 1
        self.command = [sys.executable, '-m', module, '--ros-args', *ros_args]
        self._log = open(log_path, 'wb') if log_path else subprocess.DEVNULL
        self.log_path = log_path
        try:
            self.process = subprocess.Popen(
                self.command, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, start_new_session=True,
                preexec_fn=parent_death_preexec())
        except BaseException:
            self._close_log()
            raise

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
        with holding_signals():
            for sig, grace in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0),
                               (signal.SIGKILL, 5.0)):
                if self.process.poll() is not None:
                    break
                self.send_signal(sig)
                try:
                    self.process.wait(grace)
                except subprocess.TimeoutExpired:
                    continue
            self._close_log()
            return self.process.poll()

    def _close_log(self):
        if self._log is not subprocess.DEVNULL:
            self._log.close()
            self._log = subprocess.DEVNULL

    def output(self):
        """Return what the process has written so far (its log file), as text."""
        if not self.log_path or not os.path.exists(self.log_path):
            return ''
        with open(self.log_path, 'rb') as stream:
            return stream.read().decode('utf-8', 'replace')


class ProcessGroup:
    """
    Context manager that stops every process started through it, even on errors.

    Starting and stopping hold off :class:`Interrupted` (see :func:`stop_on_signals`), so a
    signal can neither leave a started process untracked nor cut the stopping short.
    """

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
        with holding_signals():
            process = NodeProcess(module, ros_args, self.env, log_path, name)
            self.processes.append(process)
        return process

    def stop_all(self, timeout=10.0):
        """
        End every process at once: SIGINT, then SIGTERM, then SIGKILL to those still running.

        Returns name -> exit code.
        """
        with holding_signals():
            for sig, grace in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0),
                               (signal.SIGKILL, 5.0)):
                running = [p for p in self.processes if p.poll() is None]
                if not running:
                    break
                for process in running:
                    process.send_signal(sig)
                deadline = time.monotonic() + grace
                for process in running:
                    try:
                        process.wait(max(0.0, deadline - time.monotonic()))
                    except subprocess.TimeoutExpired:
                        pass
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
