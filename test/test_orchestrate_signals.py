# Copyright 2026 The resilient_mas_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
run_scenario.sh under stop signals, a busy ROS domain and a dying recorder.

Real processes throughout: the whole team is started by the script, the signal is sent to it
while the run is under way, and afterwards no process of the run may be left and the recording
must be readable by rosbags (an independent reader).
"""
import json
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

import pytest
from resilient_mas_ros.cli.orchestrate import choose_domain, other_nodes_on_domain
from resilient_mas_ros.cli.team_run import failure_order
from ros_procs import ROOT, wait_line

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]


def pair_scenario(folder):
    """
    Write paper_theorem4 with two followers (a chain from the leader) into ``folder``.

    What these tests check (the stop path, the domain, the recorder's death) is the same for any
    team, and each follower fewer is about 1.5 s of CPU fewer per run. Returns the file; its
    runs record ``pair_theorem4_theorem4.mcap``.
    """
    import yaml
    raw = yaml.safe_load((ROOT / 'config' / 'paper_theorem4.yaml').read_text())
    raw.update(name='pair_theorem4', graph={'adjacency': [[0, 0], [1, 0]], 'pinning': [1, 0]})
    path = folder / 'pair_theorem4.yaml'
    path.write_text(yaml.safe_dump(raw))
    return path


PAIR_MCAP = 'pair_theorem4_theorem4.mcap'


class Orchestrator:
    """
    run_scenario.sh on the test's exported, leased domain (it says which).

    The lease is the test's for its whole duration, so no other test's processes can be on the
    domain when the test looks for processes the run left behind. The scenario: two followers
    (:func:`pair_scenario`) unless given.
    """

    def __init__(self, ros_env, out, prefix=(), duration=20, scenario=None):
        self.out = out
        self.err_path = out / 'console.err'
        argv = list(prefix) + ['bash', str(ROOT / 'scripts' / 'run_scenario.sh'),
                               str(scenario or pair_scenario(out)), '--mode', 'lockstep',
                               '--duration', str(duration), '--out', str(out / 'run')]
        with open(self.err_path, 'w') as err:
            self.proc = subprocess.Popen(argv, cwd=ROOT, env=ros_env,
                                         stdout=subprocess.DEVNULL, stderr=err,
                                         start_new_session=True)

    @property
    def err(self):
        return self.err_path.read_text(errors='replace')

    @property
    def domain(self):
        m = re.search(r'ROS_DOMAIN_ID (\d+)', self.err)
        return m.group(1) if m else None

    def wait_started(self, timeout=120):
        log = self.out / 'run' / 'logs' / 'leader.log'
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if log.is_file() and ': start' in log.read_text(errors='replace'):
                return
            if self.proc.poll() is not None:
                raise AssertionError(f'run_scenario exited ({self.proc.returncode}) before the '
                                     f'start of the run:\n{self.err[-3000:]}')
            time.sleep(0.1)
        raise AssertionError(f'the run did not start within {timeout} s:\n{self.err[-2000:]}')

    def finish(self, timeout):
        try:
            self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                os.killpg(self.proc.pid, signal.SIGKILL)
        return self.proc.returncode


def _wait_for(pred, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.1)
    raise AssertionError(f'{what} did not happen within {timeout} s')


def _processes_of_domain(domain):
    """
    Return "PID command" of live processes whose environment has ROS_DOMAIN_ID=domain.

    Our run's children (this test process and its CLI runner, test/forked.py, excluded: the
    runner keeps the environment of the test that started it).
    """
    pids = []
    needle = f'ROS_DOMAIN_ID={domain}'.encode()
    for d in Path('/proc').iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            env = (d / 'environ').read_bytes().split(b'\0')
            state = (d / 'stat').read_text().split(') ')[-1][0]
        except OSError:
            continue
        if needle in env and state != 'Z':
            try:
                cmd = (d / 'cmdline').read_bytes().replace(b'\0', b' ').decode()[:160]
            except OSError:
                cmd = '?'
            if 'fork_runner.py' not in cmd:   # the test process's own CLI runner
                pids.append(f'{d.name} {cmd}')
    return pids


@pytest.mark.parametrize('sig,ignore_sigint', [
    (signal.SIGTERM, False), (signal.SIGHUP, False), (signal.SIGINT, True)],
    ids=['SIGTERM', 'SIGHUP', 'SIGINT ignored at start'])
def test_stop_signal_stops_every_child_and_finalizes_the_recording(
        ros_env, tmp_path, sig, ignore_sigint):
    # A job started with '&' from a script inherits SIGINT as ignored: 'trap "" INT' does that.
    prefix = ['bash', '-c', 'trap "" INT; exec "$@"', 'bash'] if ignore_sigint else []
    run = Orchestrator(ros_env, tmp_path, prefix=prefix)
    run.wait_started()
    mcap = tmp_path / 'run' / PAIR_MCAP
    assert mcap.exists(), 'the recorder did not open its file'
    os.kill(run.proc.pid, sig)
    code = run.finish(timeout=90)
    assert code == 128 + sig, (code, run.err[-3000:])
    assert f'stopped by {signal.Signals(sig).name}' in run.err, run.err[-2000:]
    left = _processes_of_domain(run.domain)
    assert not left, f'processes of the run left behind: {left}'
    assert 'did not stop within' not in run.err, run.err[-2000:]   # nobody had to be killed
    from rosbags.highlevel import AnyReader
    with AnyReader([mcap]) as reader:
        n = sum(1 for _ in reader.messages())
    assert n > 0, 'the finalized recording holds no message'


def test_sigkill_of_the_script_leaves_no_process_and_a_finished_recording(ros_env, tmp_path):
    """
    SIGKILL of run_scenario.sh leaves no process behind and a finished recording.

    An OOM kill, ``timeout -s KILL``, a cancelled CI job: the script can stop nobody, yet
    within 15 s every child is gone (each gets SIGTERM from the kernel when the
    orchestrator dies) and the recorder finalized its file on the way.
    """
    run = Orchestrator(ros_env, tmp_path)
    run.wait_started()
    mcap = tmp_path / 'run' / PAIR_MCAP
    assert mcap.exists(), 'the recorder did not open its file'
    # the orchestrator (the script execs it), the leader, two followers, the injector, the
    # monitor and the recorder
    assert len(_processes_of_domain(run.domain)) >= 7, _processes_of_domain(run.domain)
    os.kill(run.proc.pid, signal.SIGKILL)
    assert run.finish(timeout=30) == -signal.SIGKILL
    left = []

    def none_left():
        left[:] = _processes_of_domain(run.domain)
        return not left
    try:
        _wait_for(none_left, 15, 'the end of every process of the killed run')
    except AssertionError as exc:
        raise AssertionError(f'{exc}: left {left}') from None
    from rosbags.highlevel import AnyReader
    with AnyReader([mcap]) as reader:
        n = sum(1 for _ in reader.messages())
    assert n > 0, 'the finalized recording holds no message'


def test_an_intruder_taints_the_run_exit_4_with_the_reasons(ros_env, tmp_path):
    """
    A stranger publishing on /leader/state during a lockstep run: the run is tainted.

    Exit status 4, ``TAINTED`` and the intruder in the last console lines, ``tainted`` with the
    reasons in the summary file and in the report from the recording; the run's index is the
    clean in-process run's (the stranger's sample was not used; forged samples of every step
    against a keyed team: test_team_auth.py).
    """
    # the stranger is up before the run, as an observer (a publisher of a team topic would make
    # the script refuse the domain), and creates its publisher the moment the domain probe is
    # over (run.json is written then, before the team starts), so it is on the graph for the
    # whole run, however slowly processes start beside CPU burners (a stranger started only then
    # needed up to 9 s to come up: the run had to last 8 s of lockstep); a stamp before the
    # start: no step's data
    stranger = subprocess.Popen(
        [sys.executable, str(ROOT / 'test' / 'helpers' / 'hostile_pub.py'),
         '--after', str(tmp_path / 'run' / 'run.json'), '/leader/state',
         'shared', json.dumps({'frame_id': '', 'values': [0.0] * 4,
                               'stamp_ns': time.time_ns()}), 'STATE_QOS', '1', '600',
         '120'],   # stays 600 s; waits up to 120 s for the team's first reader
        env=ros_env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_line(stranger.stderr, 'waiting for', 120, 'the stranger to come up')
        run = Orchestrator(ros_env, tmp_path, duration=3,
                           scenario=ROOT / 'config' / 'paper_theorem4.yaml')
        assert wait_line(stranger.stdout, 'published', 240) is not None, \
            (stranger.poll(), run.err[-3000:])
        code = run.finish(timeout=240)
    finally:
        stranger.kill()
        stranger.wait(timeout=30)
    err = run.err
    assert code == 4, (code, err[-3000:])
    tail = err.strip().splitlines()[-6:]
    assert any('TAINTED' in ln for ln in tail), tail
    assert any('intruders: unexpected publisher on /leader/state' in ln and '/stranger' in ln
               for ln in tail), tail
    summary = json.loads((tmp_path / 'run' / 'summary_theorem4.json').read_text())
    assert summary['tainted'] and any('/leader/state' in why for why in
                                      summary['taint_reasons']), summary['taint_reasons']
    # the stranger's sample was not used: the run is the clean in-process one
    import numpy as np
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.metrics import index_statistics
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate
    sc = load_scenario(ROOT / 'config/paper_theorem4.yaml').with_overrides(duration=3.0)
    sim = simulate(sc, design_for(sc))
    steps = np.arange(0, 3001, 10)   # the monitor scores the telemetry steps (100 Hz)
    ref = index_statistics(sim.t[steps], sim.index[steps])
    for key in ('index_mean_last_third', 'index_final', 'index_max'):
        assert abs(summary[key] - ref[key]) <= 1e-9, (key, summary[key], ref[key])
    report = (tmp_path / 'run' / 'report.txt').read_text()
    assert 'TAINTED: this run cannot be trusted' in report and '/stranger' in report, report


# a node that publishes on a team topic (a stranger's leader: it takes the domain)
SQUATTER = ('import rclpy; from sensor_msgs.msg import JointState; rclpy.init(); '
            'n = rclpy.create_node("squatter"); '
            'n.create_publisher(JointState, "/leader/state", 10); rclpy.spin(n)')
# a node that only watches (as ros2 topic echo /diagnostics, rqt or a live viewer would)
OBSERVER = ('import rclpy; from diagnostic_msgs.msg import DiagnosticArray; rclpy.init(); '
            'n = rclpy.create_node("observer"); '
            'n.create_subscription(DiagnosticArray, "/diagnostics", lambda m: None, 10); '
            'rclpy.spin(n)')


def test_observers_do_not_take_a_domain_a_publisher_of_team_topics_does(ros_env):
    """
    The probe's rule on a graph that holds both: the observers are seen and not counted.

    The observers: a node reading /diagnostics, and the live view (open channel), which
    publishes its status on /diagnostics and its clients' fault commands. Judged by a node that
    has discovered them and their endpoints (a probe that had not yet would pass for the wrong
    reason).
    """
    import socket

    from resilient_mas_ros.nodes.domain_probe import _occupants
    from ros_peer import Peer

    with socket.socket() as s:   # a free port for the live view's server
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
    peer = Peer('watcher')
    started = [subprocess.Popen([sys.executable, '-c', OBSERVER], env=ros_env),
               subprocess.Popen([sys.executable, '-m', 'resilient_mas_ros.nodes.live_view',
                                 '--ros-args', '-p', f'port:={port}', '-p',
                                 'open_channel:=true'], env=ros_env, cwd=ROOT)]
    try:
        def sees_observers():
            peer.spin_some()
            names = {f'{ns.rstrip("/")}/{n}'
                     for n, ns in peer.node.get_node_names_and_namespaces()}
            return {'/observer', '/live_view'} <= names and any(
                i.node_name == 'observer'
                for i in peer.node.get_subscriptions_info_by_topic('/diagnostics')) and all(
                any(i.node_name == 'live_view'
                    for i in peer.node.get_publishers_info_by_topic(topic))
                for topic in ('/diagnostics', '/fault_injector/command'))
        _wait_for(sees_observers, 60, 'discovery of the observers and their endpoints')
        assert started[1].poll() is None, 'the live view exited'
        assert _occupants(peer.node) == []
        started.append(subprocess.Popen([sys.executable, '-c', SQUATTER], env=ros_env))
        _wait_for(lambda: (peer.spin_some(), _occupants(peer.node))[1] == ['/squatter'], 30,
                  'the squatter publishing on /leader/state to count')
    finally:
        peer.close()   # before the others: ros_peer.Peer.close
        for proc in started:
            proc.kill()
            proc.wait(timeout=30)


def test_busy_domain_is_refused_when_given(ros_env, tmp_path):
    """A domain with a stranger on a team topic: refused before the run, or the run tainted."""
    squatter = subprocess.Popen([sys.executable, '-c', SQUATTER], env=ros_env)
    try:
        dom = int(ros_env['ROS_DOMAIN_ID'])
        _wait_for(lambda: other_nodes_on_domain(dom, window=1.0) == ['/squatter'], 30,
                  'discovery of the squatter node')
        r = subprocess.run(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'),
                            'config/paper_theorem4.yaml', '--duration', '1', '--no-record',
                            '--domain', str(dom), '--out', str(tmp_path)],
                           cwd=ROOT, env=ros_env, capture_output=True, text=True, timeout=120)
    finally:
        # (the squatter's exit is not under test: a loaded machine can keep an rclpy process in
        # its middleware teardown for many seconds after SIGTERM)
        squatter.kill()
        squatter.wait(timeout=30)
    if r.returncode == 4:
        # the probe watches for DOMAIN_PROBE_S (absence cannot be awaited as an event); a
        # squatter starved of CPU for longer is not discovered in time -- then the run's own
        # nodes find it: never a success, always named (once in 7 soak repetitions, beside two CPU
        # burners and a second test run)
        assert 'TAINTED' in r.stderr and \
            'unexpected publisher on /leader/state: /squatter' in r.stderr, r.stderr[-2000:]
        return
    assert r.returncode == 2, r.stderr[-2000:]
    # (named, or -- discovered by its endpoints before its name -- as a node not named yet)
    assert f'ROS domain {dom} is in use' in r.stderr and (
        '/squatter' in r.stderr or 'a node not named yet' in r.stderr), r.stderr
    assert not (tmp_path / 'logs').exists(), 'the run started anyway'


def test_a_domain_another_run_holds_is_refused_at_once(ros_env, tmp_path):
    """
    Two runs asked for one domain on one machine: the second is refused before any node starts.

    Here this test process holds the domain's lease (as a first ``run_scenario.sh`` holds the
    one it was given from its start on) and does not hand it over: the run exits 2 naming the
    holder, whatever is (not yet) discoverable on the domain.
    """
    from resilient_mas_ros.domain_lease import LEASED_ENV

    env = {k: v for k, v in ros_env.items() if k != LEASED_ENV}
    dom = ros_env['ROS_DOMAIN_ID']
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'),
                        'config/paper_theorem4.yaml', '--duration', '1', '--no-record',
                        '--domain', dom, '--out', str(tmp_path)],
                       cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr[-2000:]
    assert f'ROS domain {dom} is held by another run of run_scenario.sh or a test suite on ' \
        'this machine' in r.stderr, r.stderr
    assert not (tmp_path / 'logs').exists(), 'the run started anyway'


def test_the_headline_names_the_process_that_failed_first():
    """
    A follower killed, then the monitor that lost it: the follower is named, not the monitor.

    The order of the processes' start (the monitor before the followers) does not decide it;
    among exits seen at once a helper comes first; processes stopped by the run come last.
    """
    bad = {'monitor': 3, 'follower_3': -9, 'leader': None, 'follower_1': None}
    assert failure_order(bad, {'follower_3': 10.0, 'monitor': 12.5}) == [
        'follower_3', 'monitor', 'leader', 'follower_1']
    assert failure_order({'monitor': 3, 'recorder': 'exited'},
                         {'monitor': 5.0, 'recorder': 5.0}) == ['recorder', 'monitor']
    assert failure_order({'monitor': 3, 'recorder': 'exited'},
                         {'monitor': 4.8, 'recorder': 5.0}) == ['monitor', 'recorder']


def test_random_domain_moves_past_busy_and_leased_ones(tmp_path, capsys):
    """A random pick skips domains with nodes on them and domains another process leased."""
    from resilient_mas_ros.domain_lease import try_lease

    busy = {5: ['/other_run/leader'], 9: ['/x']}
    picks = iter([5, 9, 5, 12, 17])

    class Rng:
        @staticmethod
        def randint(a, b):
            return next(picks)
    other = subprocess.Popen([sys.executable, '-c', 'import sys, time; '
                              'from resilient_mas_ros.domain_lease import try_lease; '
                              f'lease = try_lease(12, {str(tmp_path)!r}); print(lease.domain, '
                              'flush=True); sys.stdin.read()'], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == '12'   # another process holds domain 12
        dom, lease = choose_domain(None, probe=lambda d: busy.get(d, []), rng=Rng,
                                   lease=lambda d: try_lease(d, tmp_path))
    finally:
        other.communicate('')
    assert dom == 17 and lease.held and lease.domain == 17
    assert 'domain 12 is held by another run or test suite' in capsys.readouterr().err
    # the busy ones were released again, the chosen one is held until the run ends
    again = try_lease(5, tmp_path)
    assert again is not None and try_lease(17, tmp_path) is None
    again.release()
    lease.release()
    # a requested domain is leased too (and released again when busy): a second run on this
    # machine is refused before any node of the first is up
    mine = lambda d: try_lease(d, tmp_path)   # noqa: E731
    with pytest.raises(RuntimeError, match='domain 5 is in use'):
        choose_domain(5, probe=lambda d: busy.get(d, []), lease=mine)
    again = try_lease(5, tmp_path)
    assert again is not None
    again.release()
    dom, held = choose_domain(7, probe=lambda d: busy.get(d, []), lease=mine)
    assert dom == 7 and held.held
    with pytest.raises(RuntimeError, match='domain 7 is held by another run'):
        choose_domain(7, probe=lambda d: busy.get(d, []), lease=mine)
    held.release()
    # unless the caller holds it for this run (a test suite): then only probed
    assert choose_domain(11, probe=lambda d: busy.get(d, []), lease=mine,
                         leased_by_caller=11) == (11, None)


def test_a_recorder_that_dies_is_named_on_the_console(ros_env, tmp_path):
    run = Orchestrator(ros_env, tmp_path)
    run.wait_started()
    rec = [int(p.split()[0]) for p in _processes_of_domain(run.domain)
           # the module, not the word: the test's tmp path (in every node's file parameters)
           # holds 'recorder' too
           if 'resilient_mas_ros.nodes.recorder' in p]
    assert rec, 'no recorder process found'
    for p in rec:
        os.kill(p, signal.SIGKILL)
    code = run.finish(timeout=120)
    assert code == 1, (code, run.err[-3000:])
    assert 'recorder died' in run.err and 'recorder: exit status -9' in run.err, run.err[-3000:]
    left = _processes_of_domain(run.domain)
    assert not left, f'processes of the run left behind: {left}'


@pytest.fixture
def full_disk(tmp_path):
    """Return a 600 KiB tmpfs: a real 'No space left on device' (needs root; skips otherwise)."""
    mnt = tmp_path / 'tiny'
    mnt.mkdir()
    res = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=600k', 'tmpfs', str(mnt)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f'cannot mount a small tmpfs to fill (needs root): {res.stderr.strip()}')
    yield mnt
    subprocess.run(['umount', '-l', str(mnt)], capture_output=True)


def test_a_full_disk_is_named_on_the_console(ros_env, full_disk):
    """
    The run folder on a disk that fills up.

    The console says that the recorder died of a full disk, with its log line; exit status 1; no
    process of the run left.
    """
    res = subprocess.run(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'),
                          'config/paper_theorem4.yaml', '--mode', 'lockstep', '--duration', '3',
                          '--out', str(full_disk / 'run')],
                         cwd=ROOT, env=ros_env, capture_output=True, text=True, timeout=240)
    assert res.returncode == 1, (res.returncode, res.stderr[-3000:])
    first = next(ln for ln in res.stderr.splitlines() if 'error' in ln)
    assert 'recorder died' in first and 'No space left on device' in first, res.stderr[-3000:]
    assert 'at the timeout' not in res.stderr, res.stderr[-3000:]
    assert 'Traceback' not in res.stderr
    m = re.search(r'ROS_DOMAIN_ID (\d+)', res.stderr)
    assert m, res.stderr[-2000:]
    left = _processes_of_domain(int(m.group(1)))
    assert not left, f'processes of the run left behind: {left}'


@pytest.mark.realtime
def test_exported_domain_is_used_and_inject_finds_the_run_by_its_directory(ros_env, tmp_path):
    """
    The README's flow: ``export ROS_DOMAIN_ID``, run, then ``inject --run-dir DIR``.

    run_scenario.sh takes the exported domain (not a random one) and says so with the key line;
    ``resilient-mas inject --run-dir DIR`` from a shell with another domain reaches the run
    (domain and key from DIR/run.json): ``list`` is answered, a ``set --in 2`` accepted; the
    key without the run's id (``--fault-key`` alone) is refused: not bound to this run.
    """
    dom = ros_env['ROS_DOMAIN_ID']
    out = tmp_path / 'run'
    err_path = tmp_path / 'console.err'
    with open(err_path, 'w') as err:
        proc = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'),
                                 str(pair_scenario(tmp_path)), '--mode', 'realtime',
                                 '--duration', '300', '--no-record', '--out', str(out)],
                                cwd=ROOT, env=ros_env, stdout=subprocess.DEVNULL, stderr=err,
                                start_new_session=True)
    try:
        _wait_for(lambda: ': start' in _read(out / 'logs' / 'leader.log') or
                  proc.poll() is not None, 120, 'the start of the run')
        text = err_path.read_text()
        assert proc.poll() is None, text[-3000:]
        assert f'ROS domain {dom} from the exported ROS_DOMAIN_ID' in text, text[-2000:]
        assert f'ROS_DOMAIN_ID {dom}; fault commands: resilient-mas inject --run-dir {out}' \
            in text, text[-2000:]
        other = dict(ros_env, ROS_DOMAIN_ID=str((int(dom) + 100) % 200 + 1))
        inject = [sys.executable, '-m', 'resilient_mas_ros.cli', 'inject']
        res = subprocess.run(inject + ['list', '--run-dir', str(out), '--json'], cwd=tmp_path,
                             env=other, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
        assert 'schedule' in json.loads(res.stdout.strip().splitlines()[-1]), res.stdout
        res = subprocess.run(inject + ['set', '--agent', '2', '--channel', 'sensor', '--profile',
                                       'bias', '--value', '0.1', '--in', '2', '--run-dir',
                                       str(out)], cwd=tmp_path, env=other, capture_output=True,
                             text=True, timeout=120)
        assert res.returncode == 0, res.stdout + res.stderr
        assert json.loads(res.stdout.strip().splitlines()[-1])['event'] == 'accepted'
        # the run's key alone is not enough: a signed command must be bound to this run
        # (another run with the same key file would otherwise take this run's commands)
        run = json.loads((out / 'run.json').read_text())
        assert re.fullmatch(r'r[0-9a-f]{16}', run['run_id']), run
        res = subprocess.run(inject + ['list', '--fault-key', run['fault_key']], cwd=tmp_path,
                             env=ros_env, capture_output=True, text=True, timeout=120)
        assert res.returncode == 1, res.stdout + res.stderr
        assert f"not bound to this run ({run['run_id']})" in res.stderr, res.stderr
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGINT)
        proc.wait(timeout=120)
    assert proc.returncode == 130, err_path.read_text()[-2000:]


def _read(path):
    try:
        return path.read_text(errors='replace')
    except OSError:
        return ''
