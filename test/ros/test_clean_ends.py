"""
run_case as a real process: clean ends on every signal, exactly N + 1 samples, partial bags.

Each test starts ``python -m twolink_dynamics.tools.run_case`` on a domain of its own, finds
its node processes through /proc (by parent pid), and ends everything it started, also when
an assertion fails.
"""

import os
import signal
import subprocess
import sys

import pytest
from rclpy.node import Node
from sensor_msgs.msg import JointState
from test_bag_pipeline import start_recorder

from twolink_dynamics.bag.completeness import bag_custom_data, COMPLETE_KEY, REASON_KEY
from twolink_dynamics.bag.reader import BagReader
from twolink_dynamics.bag.repair import repair_bag
from twolink_dynamics.ros.processes import isolated_env, wait_until
from twolink_dynamics.ros.qos import STREAM_QOS
from twolink_dynamics.ros.stamps import stamp_to_ns

NODE_MODULES = ('twolink_dynamics.nodes.bag_recorder', 'twolink_dynamics.nodes.dynamics_node',
                'twolink_dynamics.nodes.trajectory_node')


def _stat(pid):
    """Return (state, parent pid) of ``pid`` from /proc, or None if it does not exist."""
    try:
        with open(f'/proc/{pid}/stat', encoding='utf-8', errors='replace') as stream:
            text = stream.read()
    except OSError:
        return None
    fields = text[text.rindex(')') + 2:].split()
    return fields[0], int(fields[1])


def _cmdline(pid):
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as stream:
            return stream.read().decode('utf-8', 'replace').split('\0')
    except OSError:
        return []


def alive(pid):
    """Tell whether ``pid`` runs (a zombie nobody has reaped yet counts as ended)."""
    stat = _stat(pid)
    return stat is not None and stat[0] not in ('Z', 'X')


def node_children(parent):
    """Return {pid: node module} of the running node processes whose parent is ``parent``."""
    found = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        stat = _stat(entry)
        if stat is None or stat[1] != parent or stat[0] in ('Z', 'X'):
            continue
        module = next((m for m in NODE_MODULES if m in _cmdline(entry)), None)
        if module is not None:
            found[int(entry)] = module
    return found


def is_node_process(pid):
    return alive(pid) and any(m in _cmdline(pid) for m in NODE_MODULES)


class RunCaseProcess:
    """``run_case`` started as a process; ``close()`` ends it and every node it started."""

    def __init__(self, domain_id, tmp_path, *args):
        tmp_path.mkdir(parents=True, exist_ok=True)
        self.bags = tmp_path / 'bags'
        self.stdout_path, self.stderr_path = tmp_path / 'stdout', tmp_path / 'stderr'
        self.children = {}
        with open(self.stdout_path, 'wb') as out, open(self.stderr_path, 'wb') as err:
            self.process = subprocess.Popen(
                [sys.executable, '-m', 'twolink_dynamics.tools.run_case', *args,
                 '--domain-id', str(domain_id), '--output', str(self.bags),
                 '--log-dir', str(tmp_path / 'logs')],
                env=isolated_env(domain_id), stdout=out, stderr=err,
                stdin=subprocess.DEVNULL, start_new_session=True)

    @property
    def pid(self):
        return self.process.pid

    def output(self):
        return (self.stdout_path.read_text(errors='replace'),
                self.stderr_path.read_text(errors='replace'))

    def wait_for_nodes(self, modules, timeout=90.0):
        """Wait until node processes of all ``modules`` run as children; return them."""
        def found():
            self.children.update(node_children(self.pid))
            return set(modules) <= set(self.children.values()) or \
                self.process.poll() is not None
        wait_until(found, timeout, period=0.05)
        assert set(modules) <= set(self.children.values()), (
            f'run_case (exit {self.process.poll()}) did not start {modules}: '
            f'{self.children} {self.output()}')
        return dict(self.children)

    def close(self):
        """SIGKILL run_case's group and each node process it started that still runs."""
        if self.process.poll() is None:
            try:
                os.killpg(self.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            self.process.wait(10)
        self.children.update(node_children(self.pid))
        for pid in self.children:
            if is_node_process(pid):
                try:
                    os.killpg(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass


@pytest.fixture
def start_run_case(domain_id, tmp_path):
    """Start run_case processes on this test's domain; every one ends after the test."""
    started = []

    def start(*args):
        run = RunCaseProcess(domain_id, tmp_path / f'run{len(started)}', *args)
        started.append(run)
        return run
    yield start
    for run in started:
        run.close()


@pytest.mark.ros
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGHUP,
                                 signal.SIGKILL])
def test_every_node_ends_when_run_case_is_signalled(sig, start_run_case):
    """Mid-run, a signal to run_case (even SIGKILL) ends every node; the bag says PARTIAL."""
    run = start_run_case('fig05', '--rate', '50')
    children = run.wait_for_nodes(NODE_MODULES)
    # The nodes start together; once the recorder has opened the bag, the run is on.
    assert wait_until(lambda: (run.bags / 'fig05' / 'metadata.yaml').exists()
                      or run.process.poll() is not None, 90.0), run.output()
    os.kill(run.pid, sig)
    gone = wait_until(lambda: not any(alive(pid) for pid in children), 60.0)
    assert gone, f'still running after {sig.name}: ' + ', '.join(
        f'{children[pid]} ({pid})' for pid in children if alive(pid))
    code = run.process.wait(60)
    out, err = run.output()
    if sig == signal.SIGKILL:
        assert code == -signal.SIGKILL
    else:
        assert code == 128 + sig, (code, out, err)
        assert 'Traceback' not in out + err, err
        lines = err.splitlines()
        assert len(lines) == 1 and f'interrupted by {sig.name}' in lines[0], err
    custom = bag_custom_data(run.bags / 'fig05')
    assert custom.get(COMPLETE_KEY) == 'false', custom
    assert 'interrupted before the run ended' in custom[REASON_KEY], custom
    if sig != signal.SIGKILL:
        assert 'bag is PARTIAL' in err


class DuplicatingEcho(Node):
    """A stray second graph: republishes, once, every feedforward_effort sample it receives."""

    def __init__(self, context):
        super().__init__('stray_feedforward_echo', context=context)
        self.seen = set()
        self.publisher = self.create_publisher(JointState, 'feedforward_effort', STREAM_QOS)
        self.create_subscription(JointState, 'feedforward_effort', self.echo, STREAM_QOS)

    def echo(self, msg):
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp not in self.seen:  # our own copies come back with a stamp already seen
            self.seen.add(stamp)
            self.publisher.publish(msg)


@pytest.mark.ros
def test_duplicate_samples_from_a_second_publisher_fail_the_run(ros_graph, start_run_case):
    """Every sample twice on feedforward_effort (same stamps): exit 1 naming the problem."""
    echo = ros_graph.add(DuplicatingEcho)
    run = start_run_case('fig22')
    ros_graph.spin_until(lambda: run.process.poll() is not None, 180.0)
    out, err = run.output()
    assert run.process.poll() == 1, (run.process.poll(), out, err)
    assert echo.seen, 'the echo received nothing from the run'
    assert 'feedforward_effort' in err and 'duplicates' in err, err
    assert 'exactly' in err and 'domain' in err and 'Traceback' not in err, err
    custom = bag_custom_data(run.bags / 'fig22')
    assert custom[COMPLETE_KEY] == 'false' and 'second publisher' in custom[REASON_KEY], custom


@pytest.mark.ros
def test_a_complete_run_is_marked_complete(start_run_case):
    run = start_run_case('fig36')
    assert run.process.wait(180) == 0, run.output()
    bag = run.bags / 'fig36'
    with BagReader(bag) as reader:
        assert reader.custom_data[COMPLETE_KEY] == 'true', reader.custom_data
        assert reader.topics['/feedforward_effort'].message_count == 101


def _publish(publisher, count):
    for k in range(count):
        msg = JointState(name=['joint1', 'joint2'], position=[0.0, 0.0], velocity=[0.0, 0.0])
        msg.header.stamp.nanosec = k * 10_000_000
        publisher.publish(msg)
    assert publisher.wait_for_all_acked()


@pytest.mark.ros
@pytest.mark.parametrize('sent, complete', [(15, 'false'), (40, 'true')])
def test_recorder_stopped_before_the_expected_samples_marks_the_bag(sent, complete,
                                                                    ros_graph, tmp_path):
    bag = tmp_path / 'bag'
    process, publisher = start_recorder(ros_graph, bag, '-p', 'expected_samples:=40')
    _publish(publisher, sent)
    assert ros_graph.spin_until(lambda: 'subscribed to' in process.output(), 10.0)
    process.send_signal(signal.SIGINT)
    assert process.wait(30) == 0, process.output()
    with BagReader(bag) as reader:
        assert reader.topics['/joint_setpoints'].message_count == sent
        assert reader.custom_data[COMPLETE_KEY] == complete, reader.custom_data
        if complete == 'false':
            assert f'{sent} of 40 samples' in reader.custom_data[REASON_KEY]


@pytest.mark.ros
def test_a_killed_recorder_leaves_a_bag_marked_partial(ros_graph, tmp_path):
    bag = tmp_path / 'bag'
    process, publisher = start_recorder(ros_graph, bag, '-p', 'expected_samples:=40')
    _publish(publisher, 40)
    process.send_signal(signal.SIGKILL)
    process.wait(10)
    assert bag_custom_data(bag)[COMPLETE_KEY] == 'false'
    repair_bag(bag)
    with BagReader(bag) as reader:
        assert reader.custom_data[COMPLETE_KEY] == 'false'
        assert 'never closed' in reader.custom_data[REASON_KEY]


@pytest.mark.ros
def test_a_second_run_case_on_the_domain_is_refused(start_run_case):
    """
    Two run_case on one domain: one of them fails naming the domain; neither hangs or crashes.

    Which one fails is a race of discovery: the second refuses to start once it sees the
    first graph's nodes, or either one's dynamics_node counts two publishers on its input
    and rejects their samples, which fails that run.  A run that ends 0 has checked every
    sample of its bags.
    """
    first = start_run_case()        # every case: it is still running when the second starts
    first.wait_for_nodes(NODE_MODULES)
    assert wait_until(lambda: (first.bags / 'fig05' / 'metadata.yaml').exists()
                      or first.process.poll() is not None, 90.0), first.output()
    second = start_run_case('fig36')
    children = second.wait_for_nodes(NODE_MODULES)
    codes = [run.process.wait(240) for run in (first, second)]
    outputs = [run.output() for run in (first, second)]
    assert all(code in (0, 1) for code in codes), (codes, outputs)
    assert 1 in codes, outputs
    for code, (out, err) in zip(codes, outputs):
        assert 'Traceback' not in out + err, err
        if code == 1:
            assert 'domain' in err, err
            assert '2 nodes named' in err or 'A second publisher of its input' in err, err
    assert wait_until(lambda: not any(alive(pid) for pid in children), 60.0)
