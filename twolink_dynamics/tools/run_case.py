"""
The main job: run paper cases through the real ROS graph and report peak torques.

One graph serves every case of a run (docs/main_job.md): ``bag_recorder``, ``dynamics_node``
and ``trajectory_node`` start once, as separate processes on an isolated graph, and the
cases are driven through standard ROS interfaces: trajectory_node runs with
``motion_service:=true`` (each case's motion is set through its parameter service, then
``~/start_motion`` plays it), and bag_recorder's ``~/split_bag`` closes one case's bag and
opens the next (its ``output``, ``expected_samples`` and run parameters set before).  The
tool collects every message they publish, checks that nothing was lost and prints the peak
|ACC|, |CENT|, |COR|, |GRV| and |TOTAL| per joint.

Every case is checked (docs/reliability.md): each data topic must have received exactly
N + 1 samples, each stamp once (a second graph on the same domain duplicates them), and the
case's bag must hold exactly what the run's own subscriber received; at the end
dynamics_node's /diagnostics must report every sample accepted, none rejected or missed, and
one stream per case.  SIGINT, SIGTERM and SIGHUP stop every node and exit 128 + the signal
(130 for Ctrl-C) with one line; a bag cut short says so in its metadata.
"""

import argparse
import os
import sys
import tempfile
import time
from typing import NamedTuple, Optional

from rcl_interfaces.srv import SetParametersAtomically
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from ..config_paths import case_file, robot_file
from ..interface import PART_TOPICS
from ..model.bang_bang_profile import sample_count
from ..model.motion import motion_from_parameters, MotionError
from ..model.paper_cases import PAPER_CASES
from ..model.robot_params import load_robot_params, RobotParamsError
from ..model.torque_split import PART_LABELS, PARTS
from ..nodes.trajectory_node import MOTION_PARAMETERS
from ..ros.graph import default_domain_id, node_arguments, NodeGraph
from ..ros.node_main import EXECUTORS
from ..ros.parameter_sources import (
    ParameterSourceError, read_params_file, requested_parameters)
from ..ros.processes import Interrupted, stop_on_signals
from ..ros.server_handshake import ServerHandshake
from ..ros.stamps import stamp_to_ns

# The bag, URDF and collector modules (numba, pinocchio, rosbags) are imported where they
# are used, after the node processes have been started: they cost seconds.

#: Topics of which a run publishes exactly N + 1 samples (besides the feedforward parts).
SETPOINT_TOPICS = ('joint_setpoints', 'joint_setpoint_trajectory')
#: The node names of one graph; two of a name on the domain mean a second graph there.
GRAPH_NODES = ('trajectory_node', 'dynamics_node', 'bag_recorder')
#: What our node processes log once they are up (their services exist).
READY_LINES = {'trajectory_node': 'motion service: call', 'bag_recorder': 'recording ['}
#: A case's messages are taken once every topic has N + 1 and none came for this long [s].
SETTLE_PERIOD = 0.1
#: Once every setpoint of a case is in, its feedforward must follow within this [s].
FEEDFORWARD_LAG = 10.0
#: How long [s] a service of the graph may take to answer.
SERVICE_TIMEOUT = 15.0
#: [s] How long a failure waits for discovery to show another graph's nodes (2-3 s here).
DISCOVERY_WAIT = 6.0
#: Values of the motion parameters a params file does not give (an empty array: not given).
MOTION_DEFAULTS = {'case': '', 'start_positions': [], 'goal_positions': [], 'duration': 0.0,
                   'average_speed': 0.0, 'peak_speed': 0.0}


class RunError(RuntimeError):
    """A run did not complete: a node failed, or messages were lost."""


class CaseRun(NamedTuple):
    """What one case produced: the collector's messages and the expected sample count."""

    case: str
    expected: int
    messages: dict
    parameters: dict


class CaseSpec(NamedTuple):
    """One case of a run: its name, the trajectory_node params file, T [s] and its bag."""

    case: str
    params_file: str
    duration: float
    bag: Optional[str]


def _recorder_subscribed(node, topics):
    """Tell whether bag_recorder's subscriptions to all ``topics`` are in the graph."""
    return all(any(info.node_name == 'bag_recorder'
                   for info in node.get_subscriptions_info_by_topic(topic))
               for topic in topics)


def motion_file_duration(path: str) -> float:
    """Return the duration T [s] of the motion a trajectory_node params file describes."""
    try:
        document = read_params_file(path)
        values = {}
        for key in ('/**', 'trajectory_node', '/trajectory_node'):
            values.update(document.get(key, {}).get('ros__parameters', {}))
        return motion_from_parameters(values).duration
    except (ParameterSourceError, MotionError) as exc:
        raise RunError(f'motion file {path!r}: {exc}') from None


def case_spec(case, bag=None, motion=None):
    """Return the CaseSpec of a paper case, or of ``motion`` (a params file) named ``case``."""
    if motion:
        return CaseSpec(case, motion, motion_file_duration(motion), bag)
    return CaseSpec(case, case_file(case), PAPER_CASES[case].duration, bag)


def _parameter(name, value):
    """Return an rclpy Parameter for a params-file value (an empty list as an empty array)."""
    if isinstance(value, list) and not value:
        return Parameter(name, Parameter.Type.STRING_ARRAY, [])
    return Parameter(name, value=value)


def _dynamics_report(message):
    """Return (status, values) of dynamics_node's status in a DiagnosticArray, or None."""
    for status in message.status:
        if status.hardware_id.rsplit('/', 1)[-1] == 'dynamics_node':
            return status, {kv.key: kv.value for kv in status.values}
    return None


class CaseGraph:
    """
    One graph that runs ``specs`` one after the other; ``with`` ends every process.

    :meth:`run_next` runs the next case and returns its CaseRun, after every check; the
    processes start on the first call.  With a ``bag`` in the specs, a bag_recorder process
    records each case to its bag (``~/split_bag`` between cases).  ``executor`` is what the
    node processes spin with (``single_threaded`` or ``events``).  ``robot_description``: a
    URDF file the dynamics node computes instead of the paper arm of ``robot_path`` (the
    first motion file's ``/**`` section, joint_names etc., is the URDF arm's too).
    """

    def __init__(self, specs, robot_path, rate=100.0, input_topic='joint_states',
                 domain_id=None, log_dir=None, timeout=60.0, overwrite=False,
                 executor='single_threaded', robot_description=None):
        self.specs = list(specs)
        self.robot_path = robot_path
        self.rate = float(rate)
        self.input_topic = input_topic
        self.domain_id = default_domain_id() if domain_id is None else domain_id
        self.log_dir = log_dir
        self.timeout = timeout
        self.overwrite = overwrite
        self.executor = executor
        self.robot_description = robot_description
        self.record = self.specs[0].bag is not None
        self.index = 0
        #: The index of the case whose motion has been started last.
        self.begun = None
        #: The bag the recorder writes now (None before it starts, or without bags).
        self.recording = None
        self.accepted = 0
        self.graph = None
        self.collector = None
        self.recorder_parameters = {}
        self.feedforward_topics = list(PART_TOPICS.values())
        self.counted_topics = self.feedforward_topics + list(SETPOINT_TOPICS)

    # Start and end ---------------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    @property
    def processes(self):
        """Return the node processes by name (none before the first case)."""
        return self.graph.processes if self.graph is not None else {}

    def robot_sources(self, spec):
        """Return (params files, parameters) that give ``spec``'s nodes the robot."""
        if self.robot_description:
            return [spec.params_file], {'robot_description_file': self.robot_description}
        return [self.robot_path], {}

    def recorder_run_sources(self, spec):
        """Return (params files, parameters) whose values the recorder keeps in the bag."""
        files, parameters = self.robot_sources(spec)
        return ([*files, spec.params_file],
                {**parameters, 'rate': self.rate, 'input': self.input_topic})

    def spin_until(self, predicate, seconds):
        """Spin the collector until ``predicate()`` holds or ``seconds`` pass."""
        return self.graph.spin_until(predicate, seconds)

    def start(self):
        """Start the node processes and wait until the graph is up and its services answer."""
        first = self.specs[0]
        log_dir = self.log_dir or tempfile.mkdtemp(prefix='twolink_run_')
        self.graph = graph = NodeGraph(self.domain_id, log_dir)
        spin_with = {'executor': self.executor}
        listeners = 1 + self.record  # the collector, the recorder
        robot_files, robot = self.robot_sources(first)
        dynamics = {**robot, 'input': self.input_topic, **spin_with}
        # All three start at once (Python and DDS start-up cost seconds each): nothing is
        # published before the first ~/start_motion, which comes once all are matched.
        # dynamics_node opens its input once its writers have matched both listeners:
        # nothing it computes is then lost to a reader it does not know yet.
        graph.start('dynamics_node', {**dynamics, 'wait_for_subscribers': listeners,
                                      'wait_for_part_subscribers': listeners}, robot_files)
        if self.record:
            expected = sample_count(first.duration, self.rate) + 1
            self.recording = first.bag
            run_files, run = self.recorder_run_sources(first)
            graph.start('bag_recorder', {
                **run, 'output': first.bag, 'overwrite': bool(self.overwrite),
                'expected_samples': expected, **spin_with},
                run_files)
        requested = requested_parameters(
            ['--ros-args', *node_arguments(dynamics, robot_files)], 'dynamics_node')
        max_gap = requested.values['max_gap'].value if 'max_gap' in requested.values else 0.5
        period = (requested.values['diagnostics_period'].value
                  if 'diagnostics_period' in requested.values else 1.0)
        self.diagnostics_timeout = float(period) + 5.0
        on_states = self.input_topic == 'joint_states'
        graph.start('trajectory_node', {
            'rate': self.rate, 'wait_for_subscribers': listeners + on_states,
            'wait_for_trajectory_subscribers': listeners + (not on_states),
            'motion_service': True,
            # Each case a stream of its own for dynamics_node (acceleration 0 at k = 0).
            'motion_gap': float(max_gap) + 0.05, **spin_with}, [first.params_file])

        from ..nodes.bag_recorder import DEFAULT_TOPICS
        from ..ros.collector import Collector
        if self.record:
            self.recorder_parameters = self.run_parameters(first)
        # The graph's context has no rclpy signal handlers: the tool's own (stop_on_signals)
        # stop the nodes in order.
        self.collector = node = graph.add(Collector, name=f'twolink_run_collector_{os.getpid()}')
        self.clients = {
            'start_motion': node.create_client(Trigger, '/trajectory_node/start_motion'),
            'trajectory_node': node.create_client(
                SetParametersAtomically, '/trajectory_node/set_parameters_atomically')}
        if self.record:
            self.clients['split_bag'] = node.create_client(Trigger, '/bag_recorder/split_bag')
            self.clients['bag_recorder'] = node.create_client(
                SetParametersAtomically, '/bag_recorder/set_parameters_atomically')
        # Our own processes say they are up (a second graph's nodes on the domain could
        # answer the services and match the topics before ours exist).
        ready = {'trajectory_node': READY_LINES['trajectory_node']}
        if self.record:
            ready['bag_recorder'] = READY_LINES['bag_recorder']
        # Created after the clients: once it is done, the servers have matched them too.
        handshake = ServerHandshake(node, list(ready))

        def up():
            self.check_processes(first.case)
            return (all(line in self.processes[name].output() for name, line in ready.items())
                    and node.publishers_matched(self.feedforward_topics + list(SETPOINT_TOPICS))
                    and (not self.record or _recorder_subscribed(node, DEFAULT_TOPICS))
                    and all(c.service_is_ready() for c in self.clients.values())
                    and handshake.done())
        if not self.spin_until(up, self.timeout):
            unanswered = handshake.missing()
            raise RunError(f'{first.case}: the nodes did not come up in {self.timeout} s'
                           + (f' ({", ".join(unanswered)} did not answer get_parameters)'
                              if unanswered else '')
                           + f' (see the logs in {log_dir}).{self.rivals()}')

    def close(self):
        """End every process and the collector (also on errors and signals)."""
        if self.graph is not None:
            self.graph.close()
        self.graph = self.collector = None

    # Checks ------------------------------------------------------------------------------
    def check_processes(self, case):
        """Fail with a node's output if one of them has ended."""
        for name, process in self.processes.items():
            code = process.poll()
            if code is not None:
                raise RunError(f'{case}: {name} failed (exit {code}):\n{process.output()}')

    def rivals(self):
        """Return a sentence naming nodes of another graph on the domain, or ''."""
        names = [name for name, _ns in self.collector.get_node_names_and_namespaces()]
        doubled = {n: names.count(n) for n in GRAPH_NODES if names.count(n) > 1}
        if not doubled:
            return ''
        listed = ', '.join(f'{count} nodes named {name}' for name, count in doubled.items())
        return (f' ROS domain {self.domain_id} has {listed} (a second run_case or node '
                'graph there?): give each run a domain of its own (--domain-id).')

    def rivals_after_discovery(self, timeout=DISCOVERY_WAIT):
        """Return :meth:`rivals`, waiting up to ``timeout`` s for discovery to show them."""
        found = ['']

        def seen():
            found[0] = self.rivals()
            return bool(found[0])
        self.spin_until(seen, timeout)
        return found[0]

    def check_rivals(self, case):
        rivals = self.rivals()
        if rivals:
            raise RunError(f'{case}: another graph is on the domain.{rivals}')

    # Services ----------------------------------------------------------------------------
    def call(self, client, request, what):
        """Call a service of the graph; return its response (a node that dies fails it)."""
        future = client.call_async(request)
        if not self.spin_until(lambda: future.done() or self.poll_dead(), SERVICE_TIMEOUT):
            server = self.processes.get(client.srv_name.split('/')[1])
            log = f'; its log ends:\n{server.output()[-2000:]}' if server is not None else ''
            raise RunError(f'{what}: no answer from {client.srv_name} in {SERVICE_TIMEOUT} s'
                           + log)
        if not future.done():
            self.check_processes(what)
        return future.result()

    def poll_dead(self):
        return any(p.poll() is not None for p in self.processes.values())

    def set_parameters(self, node_name, parameters, what):
        """Set ``parameters`` (rclpy Parameters) on ``node_name`` at once, or fail saying why."""
        request = SetParametersAtomically.Request(
            parameters=[p.to_parameter_msg() for p in parameters])
        result = self.call(self.clients[node_name], request, what).result
        if not result.successful:
            raise RunError(f'{what}: {node_name} refused the parameters: {result.reason}')

    def run_parameters(self, spec):
        """Return the run parameters the recorder keeps for ``spec``'s bag (name -> value)."""
        from ..nodes.bag_recorder import OWN_PARAMETERS
        files, parameters = self.recorder_run_sources(spec)
        requested = requested_parameters(['--ros-args', *node_arguments(parameters, files)],
                                         'bag_recorder')
        return {name: r.value for name, r in requested.values.items()
                if name not in OWN_PARAMETERS and not name.startswith('qos_overrides')}

    def motion_parameters(self, spec):
        """Return the trajectory_node motion parameters of ``spec``'s params file."""
        requested = requested_parameters(['--ros-args', '--params-file', spec.params_file],
                                         'trajectory_node')
        values = dict(MOTION_DEFAULTS)
        values.update({n: r.value for n, r in requested.values.items()
                       if n in MOTION_PARAMETERS})
        return [Parameter(n, Parameter.Type.DOUBLE_ARRAY, [])
                if isinstance(v, list) and not v else Parameter(n, value=v)
                for n, v in values.items()]

    def prepare_next_bag(self, spec):
        """Give the recorder ``spec``'s bag, sample count and run parameters, for a split."""
        values = self.run_parameters(spec)
        parameters = [_parameter(n, v) for n, v in values.items()]
        parameters += [Parameter(n, Parameter.Type.NOT_SET)
                       for n in self.recorder_parameters if n not in values]
        expected = sample_count(spec.duration, self.rate) + 1
        parameters += [Parameter('output', value=spec.bag),
                       Parameter('overwrite', value=bool(self.overwrite)),
                       Parameter('expected_samples', value=expected)]
        self.set_parameters('bag_recorder', parameters, spec.case)
        self.recorder_parameters = values

    # One case ----------------------------------------------------------------------------
    def begin(self, index):
        """Start the motion of case ``index`` (set first; trajectory_node starts with case 0)."""
        spec = self.specs[index]
        if index > 0:
            self.set_parameters('trajectory_node', self.motion_parameters(spec), spec.case)
        self.check_rivals(spec.case)
        self.collector.clear()
        answer = self.call(self.clients['start_motion'], Trigger.Request(), spec.case)
        if not answer.success:
            # Our trajectory_node is idle here: a refusal may come from another graph's node
            # of that name, which discovery may not have shown yet (run_next says so).
            raise RunError(f'{spec.case}: trajectory_node did not start the motion: '
                           f'{answer.message}.')
        self.begun = index

    def run_next(self, progress=None):
        """Run the next case; return its CaseRun once every check has passed."""
        try:
            return self._run_next(progress)
        except RunError as exc:
            # Whatever failed, a second graph on the domain is the likeliest cause: say so.
            if 'ROS domain' in str(exc) or self.collector is None:
                raise
            rivals = self.rivals_after_discovery()
            if not rivals:
                raise
            raise RunError(f'{exc}{rivals}') from None

    def _run_next(self, progress):
        spec = self.specs[self.index]
        following = self.specs[self.index + 1] if self.index + 1 < len(self.specs) else None
        case = spec.case
        expected = sample_count(spec.duration, self.rate) + 1
        if self.collector is None:
            self.start()
        collector = self.collector
        if self.begun != self.index:
            self.begin(self.index)

        setpoints_done = []

        def received():
            self.check_processes(case)
            if progress is not None:
                progress(collector.count('feedforward_effort'), expected)
            if not setpoints_done and all(collector.count(t) >= expected
                                          for t in SETPOINT_TOPICS):
                setpoints_done.append(time.monotonic())
            return all(collector.count(t) >= expected for t in self.counted_topics) or (
                # every setpoint is in, but feedforward is missing (dynamics_node rejected it)
                setpoints_done and time.monotonic() - setpoints_done[0] > FEEDFORWARD_LAG)
        arrived = self.spin_until(received, self.timeout + spec.duration)
        if not arrived or not all(collector.count(t) >= expected for t in self.counted_topics):
            counts = {t: collector.count(t) for t in self.counted_topics}
            what = ('the motion did not arrive in time' if not setpoints_done else
                    'not every setpoint gave a feedforward')
            raise RunError(f'{case}: {what}: received {counts} of {expected} samples per '
                           f'topic.{self.diagnostics_summary()}{self.rivals()}\n'
                           f'trajectory_node:\n{self.processes["trajectory_node"].output()}')
        self.settle()
        messages = {t: list(m) for t, m in collector.messages.items()}
        collector.clear()
        self.accepted += expected
        _check_samples(case, messages, self.counted_topics, expected, self.domain_id,
                       self.rivals())
        if following is None:
            self.check_diagnostics(case)
            if self.record:
                # The recorder first, while the writers live: a reader that lags (the
                # recorder's Python callbacks at 1 kHz) gets the tail only from writers that
                # still exist; it waits for its expected samples before it closes the bag.
                code = self.processes['bag_recorder'].stop()
                self.graph.stop_all()
                if code != 0:
                    raise RunError(f'{case}: bag_recorder failed (exit {code}):\n'
                                   f'{self.processes["bag_recorder"].output()}')
        else:
            if self.record:
                self.prepare_next_bag(following)
                answer = self.call(self.clients['split_bag'], Trigger.Request(), case)
                if not answer.success:
                    raise RunError(f'{case}: bag_recorder did not split the bag: '
                                   f'{answer.message}')
                self.recording = following.bag
            # The next motion plays (after motion_gap) while this case's bag is checked.
            self.begin(self.index + 1)
        if self.record:
            _check_bag(case, spec.bag, messages)
        self.index += 1
        return CaseRun(case, expected, messages,
                       {'case': case, 'rate': self.rate, 'input': self.input_topic,
                        'bag': spec.bag})

    def settle(self):
        """Spin until no message has come for SETTLE_PERIOD (stragglers, duplicates)."""
        counts = [None]
        quiet_since = [time.monotonic()]

        def quiet():
            now = [self.collector.count(t) for t in self.collector.messages]
            if now != counts[0]:
                counts[0], quiet_since[0] = now, time.monotonic()
            return time.monotonic() - quiet_since[0] >= SETTLE_PERIOD
        self.spin_until(quiet, 2.0)

    def diagnostics_summary(self):
        """Return what dynamics_node last said on /diagnostics (and what it suggests), or ''."""
        reports = [r for r in map(_dynamics_report, self.collector.messages['/diagnostics'])
                   if r is not None]
        if not reports:
            return ''
        status, values = reports[-1]
        rejected = {k: v for k, v in values.items() if k.startswith('rejected.') and v != '0'}
        text = f' dynamics_node on /diagnostics: {status.message}'
        if rejected:
            text += f' ({", ".join(f"{k} {v}" for k, v in rejected.items())})'
        if 'rejected.multiple_publishers' in rejected:
            text += (f'. A second publisher of its input was on ROS domain {self.domain_id} '
                     '(a second run_case?): give each run a domain of its own (--domain-id).')
        return text

    def check_diagnostics(self, case):
        """
        Wait for dynamics_node's report of the whole run; fail unless it is clean.

        Every sample of every case accepted, none rejected or missed, one stream per case.
        """
        collector = self.collector
        reports = []

        def reported():
            self.check_processes(case)
            reports.extend(r for r in map(_dynamics_report, collector.messages['/diagnostics'])
                           if r is not None)
            collector.messages['/diagnostics'].clear()
            return any(int(values.get('accepted', 0)) >= self.accepted
                       for _status, values in reports)
        if not self.spin_until(reported, self.diagnostics_timeout):
            last = reports[-1][0].message if reports else 'nothing'
            raise RunError(f'{case}: dynamics_node did not report all {self.accepted} samples '
                           f'on /diagnostics in {self.diagnostics_timeout} s (last: {last})')
        status, values = next((s, v) for s, v in reports
                              if int(v.get('accepted', 0)) >= self.accepted)
        wanted = {'accepted': str(self.accepted), 'rejected': '0', 'missed': '0',
                  'streams_started': str(len(self.specs))}
        wrong = {k: values.get(k) for k, v in wanted.items() if values.get(k) != v}
        if wrong:
            rejected = {k: v for k, v in values.items() if k.startswith('rejected.') and v != '0'}
            hint = self.rivals() or (
                f' A second publisher of its input was on ROS domain {self.domain_id} (a second '
                'run_case?): give each run a domain of its own (--domain-id).'
                if 'rejected.multiple_publishers' in rejected else '')
            raise RunError(f'{case}: dynamics_node reports {wrong} where the run expects '
                           f'{ {k: wanted[k] for k in wrong} }: {status.message} '
                           f'{rejected or ""}{hint}')


def run_case(case, robot_path, rate=100.0, input_topic='joint_states', domain_id=None,
             log_dir=None, timeout=60.0, bag=None, overwrite=False,
             progress=None, executor='single_threaded', robot_description=None,
             motion=None):
    """
    Run one case end to end on a graph of its own; return a CaseRun with every message.

    With ``bag`` (a directory), a bag_recorder process records the run there, and the run
    fails unless the bag holds every message the in-process collector received.
    ``executor`` is what the node processes spin with (``single_threaded`` or ``events``).
    ``robot_description``: a URDF file the dynamics node computes instead of the paper arm
    of ``robot_path``. ``motion``: a trajectory_node params file (joint_names,
    start_positions, goal_positions, duration) run instead of the paper case ``case``,
    which then only names the run.  Many cases on one graph: :class:`CaseGraph`.
    """
    spec = case_spec(case, bag, motion)
    with CaseGraph([spec], robot_path, rate, input_topic, domain_id, log_dir, timeout,
                   overwrite, executor, robot_description) as graph:
        return graph.run_next(progress)


def _check_samples(case, messages, topics, expected, domain_id, rivals=''):
    """Fail unless every topic of ``topics`` received exactly ``expected`` stamps, each once."""
    problems, duplicated = [], False
    for topic in topics:
        stamps = [stamp_to_ns(m.header.stamp) for m in messages[topic]]
        repeated = len(stamps) - len(set(stamps))
        if repeated:
            duplicated = True
            problems.append(f'{topic}: {len(stamps)} samples, {repeated} of them a stamp '
                            'received before (duplicates)')
        elif len(stamps) != expected:
            problems.append(f'{topic}: {len(stamps)} samples')
    if not problems:
        return
    hint = rivals or (f' Another publisher is on ROS domain {domain_id} (a second run_case, '
                      'node or bag replay?): give each run a domain of its own (--domain-id).'
                      if duplicated else '')
    raise RunError(f'{case}: expected exactly {expected} samples per topic, each stamp once; '
                   f'{"; ".join(problems)}.{hint}')


def _fingerprint(msg):
    """Return what identifies one received sample: its stamp and its joint values."""
    stamp = stamp_to_ns(msg.header.stamp)
    if hasattr(msg, 'effort'):
        return (stamp, tuple(msg.name), tuple(float(v) for v in msg.position),
                tuple(float(v) for v in msg.velocity), tuple(float(v) for v in msg.effort))
    return (stamp, tuple(msg.joint_names), len(msg.points))


def _check_bag(case, bag, messages):
    """Fail unless the bag holds exactly the samples the collector got on every data topic."""
    from ..bag.reader import BagReader
    from ..bag.typestore import BagError
    try:
        _compare_bag(case, bag, messages, BagReader)
    except BagError as exc:
        raise RunError(f'{case}: bag {bag} cannot be read: {exc}') from None


def _compare_bag(case, bag, messages, reader_class):
    received = {t: sorted(_fingerprint(m) for m in msgs) for t, msgs in messages.items()
                if t != '/diagnostics'}
    recorded = {t: [] for t in received}
    with reader_class(bag) as reader:
        wanted = [name for name in reader.topics if name.lstrip('/') in received]
        for message in reader.messages(wanted):
            recorded[message.topic.lstrip('/')].append(_fingerprint(message.msg))
    differ = {t: (len(received[t]), len(recorded[t])) for t in received
              if sorted(recorded[t]) != received[t]}
    if differ:
        raise RunError(f'{case}: bag {bag} disagrees with what was received '
                       f'(received, recorded): {differ}')


def run_joint_names(run: CaseRun):
    """Return the joint names of a run, as its feedforward messages give them."""
    messages = run.messages[PART_TOPICS['total']]
    return list(messages[0].name) if messages else ['joint1', 'joint2']


def peak_table(run: CaseRun, joint_names=None):
    """Peak |torque| [N m] per part and joint from the received feedforward messages."""
    joint_names = run_joint_names(run) if joint_names is None else joint_names
    peaks = {}
    for part in PARTS:
        values = [msg.effort for msg in run.messages[PART_TOPICS[part]]]
        peaks[part] = [max((abs(v[j]) for v in values), default=0.0)
                       for j in range(len(joint_names))]
    return peaks


def format_peak_table(run: CaseRun, joint_names=None):
    """Return the peak table as text: one row per part, one column per joint."""
    joint_names = run_joint_names(run) if joint_names is None else joint_names
    peaks = peak_table(run, joint_names)
    width = max([12] + [len(j) + 2 for j in joint_names])
    lines = [f'{run.case}: {run.expected} samples per topic received',
             f'  {"peak |tau| [N m]":<18}' + ''.join(f'{j:>{width}}' for j in joint_names)]
    for part in PARTS:
        lines.append(f'  {PART_LABELS[part]:<18}'
                     + ''.join(f'{v:{width}.6f}' for v in peaks[part]))
    return '\n'.join(lines)


def parse_args(argv):
    parser = argparse.ArgumentParser(
        prog='run_case', description='Run paper cases through trajectory_node, dynamics_node '
        'and bag_recorder (separate processes, one isolated graph for all cases), record each '
        'case to a bag of its own and print peak torques.')
    parser.add_argument('cases', nargs='*', metavar='CASE',
                        help=f'paper cases to run (default: all of {", ".join(PAPER_CASES)})')
    parser.add_argument('--robot-description', default=None, metavar='URDF',
                        help='URDF file of the arm to compute (default: the paper arm of '
                        '--robot)')
    parser.add_argument('--motion', default=None, metavar='PARAMS_FILE',
                        help='trajectory_node params file of the motion to run (joint_names, '
                        'start_positions, goal_positions, duration) instead of paper cases')
    parser.add_argument('--robot', default=None,
                        help='robot parameter file (default: config/paper_robot.yaml)')
    parser.add_argument('--rate', type=float, default=100.0, help='setpoint rate [Hz]')
    parser.add_argument('--input', choices=('joint_states', 'joint_trajectory'),
                        default='joint_states', help='dynamics_node input topic')
    parser.add_argument('--output', default=None,
                        help='folder for the bags, one per case (default: runs/<date-time>)')
    parser.add_argument('--no-record', action='store_true', help='do not record bags')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace bags already in the output folder')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS_DOMAIN_ID of the run graph (default: $ROS_DOMAIN_ID, else '
                        'one derived from the process id)')
    parser.add_argument('--log-dir', default=None, help='where node logs go (default: temp)')
    parser.add_argument('--executor', choices=EXECUTORS, default='single_threaded',
                        help='executor the node processes spin with')
    args = parser.parse_args(argv)
    unknown = [c for c in args.cases if c not in PAPER_CASES]
    if unknown:
        parser.error(f'unknown case(s) {unknown}; known: {", ".join(PAPER_CASES)}')
    if not args.rate > 0:
        parser.error('--rate must be > 0')
    if args.motion and args.cases:
        parser.error('give paper cases or --motion, not both')
    for path in (args.motion, args.robot_description):
        if path and not os.path.isfile(path):
            parser.error(f'no such file: {path}')
    return args


def progress_bar(label):
    """Return a callback drawing ``label [#####.....] k/n`` on one terminal line."""
    interactive = sys.stdout.isatty()
    shown = [-1]

    def draw(done, total):
        filled = int(30 * min(done, total) / max(total, 1))
        if interactive and filled != shown[0]:
            shown[0] = filled
            print(f'\r{label} [{"#" * filled}{"." * (30 - filled)}] {done}/{total}', end='',
                  flush=True)
    return draw


def _output_folder(path):
    """Create the bag folder ``path``; return None, or one line saying why it cannot be used."""
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        where = f' ({exc.filename})' if exc.filename and str(exc.filename) != path else ''
        return f'cannot write bags to --output {path}: {reason}{where}'
    return None


def _interrupted_line(exc, bag):
    """Return the one line printed when a signal stopped the run."""
    from ..bag.completeness import bag_custom_data, partial_line
    line = f'run_case: interrupted by {exc.name}; every node was stopped'
    if bag is not None and os.path.isdir(bag):
        partial = partial_line(bag_custom_data(bag))
        line += f'; {bag}: {partial}' if partial else f'; bag {bag} kept'
    return line


def main(argv=None):
    """Run the command line; return the exit status (128 + signal when interrupted)."""
    current = {'graph': None}
    with stop_on_signals():
        try:
            return _main(argv, current)
        except Interrupted as exc:
            if sys.stdout.isatty():
                print()
            graph = current['graph']
            bag = graph.recording if graph is not None else None
            print(_interrupted_line(exc, bag), file=sys.stderr, flush=True)
            return exc.exit_code


def _main(argv, current):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    robot_path = args.robot or robot_file()
    try:
        robot = load_robot_params(robot_path)
    except RobotParamsError as exc:
        print(f'run_case: {exc}', file=sys.stderr)
        return 2
    try:
        if args.motion:
            motion_file_duration(args.motion)
        if args.robot_description:
            from ..model.urdf_model import RobotDescriptionError, UrdfChainModel
            try:
                UrdfChainModel.from_urdf_file(args.robot_description)
            except RobotDescriptionError as exc:
                raise RunError(str(exc)) from None
    except RunError as exc:
        print(f'run_case: {exc}', file=sys.stderr)
        return 2
    if args.motion:
        cases = [os.path.splitext(os.path.basename(args.motion))[0]]
    else:
        cases = args.cases or list(PAPER_CASES)
    output = None
    if not args.no_record:
        output = args.output or os.path.join('runs', time.strftime('%Y%m%d-%H%M%S'))
        problem = _output_folder(output)
        if problem:
            print(f'run_case: {problem}', file=sys.stderr)
            return 2
    if args.robot_description:
        print(f'robot {args.robot_description} (URDF)')
    else:
        print(f'robot {robot_path}: {robot} (the paper gives no numbers: assumed values)')
    specs = []
    for case in cases:
        bag = None if output is None else os.path.join(output, case)
        specs.append(case_spec(case, bag, args.motion))
    with CaseGraph(specs, robot_path, args.rate, args.input, args.domain_id, args.log_dir,
                   overwrite=args.overwrite, executor=args.executor,
                   robot_description=args.robot_description) as graph:
        current['graph'] = graph
        for i, spec in enumerate(specs, 1):
            started = time.monotonic()
            label = f'[{i}/{len(specs)}] {spec.case}'
            print(f'{label} ...', flush=True)
            try:
                run = graph.run_next(progress_bar(label))
            except RunError as exc:
                print(f'\nrun_case: {exc}', file=sys.stderr)
                return 1
            if sys.stdout.isatty():
                print()
            recorded = f', recorded to {spec.bag}' if spec.bag else ''
            print(format_peak_table(run), f'\n  ({time.monotonic() - started:.1f} s{recorded})',
                  flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
