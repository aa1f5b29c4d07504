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
Replay as a real process.

Round trip through the recorder, options seen by a live subscriber (selection, offset, prefix,
scenario /clock, loop), and bad input files.
"""
from collections import Counter
import json
import re
import signal
import subprocess
import sys
import time

from forked import cli
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from recording_helpers import (by_topic, publisher_cmd, recorder_cmd, ROOT, sent_counts,
                               STORE, wait_exit, wait_for_log)
from resilient_mas_ros.recording import msgdef
from resilient_mas_ros.recording.bag_metadata import OfferedQos
from resilient_mas_ros.recording.mcap_io import RecordingWriter
from ros_procs import Procs
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

JS = 'sensor_msgs/msg/JointState'
STR = 'std_msgs/msg/String'
T0 = 1_700_000_000_000_000_000
RELIABLE = OfferedQos('unknown', 0, 'reliable', 'volatile')
LATCHED = OfferedQos('unknown', 0, 'reliable', 'transient_local')


def js_bytes(seq):
    T = STORE.types
    msg = T[JS](header=T['std_msgs/msg/Header'](
        stamp=T['builtin_interfaces/msg/Time'](sec=seq, nanosec=0), frame_id=str(seq)),
        name=['x'], position=np.array([float(seq)]), velocity=np.array([], dtype=float),
        effort=np.array([], dtype=float))
    return bytes(STORE.serialize_cdr(msg, JS))


def str_bytes(text):
    return bytes(STORE.serialize_cdr(STORE.types[STR](data=text), STR))


def synthetic(path, streams, start_ns=None, flush_every=0):
    """
    Write a recording of ``streams`` and return its payloads per topic.

    Return a recording: ``streams`` = {topic: [(offset_ns, payload), ...]} (JointState), plus a
    /mas/start at T0 carrying ``start_ns`` if given; returns {topic: [payload, ...]}.
    """
    events = [(off, t, d) for t, items in streams.items() for off, d in items]
    with RecordingWriter(path) as w:
        cids = {t: w.add_topic(t, JS, msgdef.full_text(JS), [RELIABLE]) for t in streams}
        if start_ns is not None:
            c = w.add_topic('/mas/start', STR, msgdef.full_text(STR), [LATCHED])
            w.write(c, T0, T0, str_bytes(json.dumps({'start_ns': start_ns, 'dt_ns': 10**7})))
        for k, (off, topic, data) in enumerate(sorted(events)):
            w.write(cids[topic], T0 + off, T0 + off, data)
            if flush_every and (k + 1) % flush_every == 0:
                w.flush()
    return {t: [d for _, d in sorted(items)] for t, items in streams.items()}


@pytest.fixture
def probe(ros_env):
    """Return a node on a private Context in the test's domain, and a spin function."""
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('replay_probe', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    yield node, lambda: ex.spin_once(timeout_sec=0.02)
    ex.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def replay_argv(path, *opts):
    return [sys.executable, '-m', 'resilient_mas_ros.cli', 'replay', str(path), *opts]


def spin_until(spin, pred, timeout, what):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        spin()
        if pred():
            return
    raise AssertionError(f'timed out after {timeout} s waiting for {what}')


@pytest.mark.ros
def test_round_trip_record_replay_record(ros_env, tmp_path):
    """
    Record, replay and record the replay: same payloads, same order.

    Record -> replay --prefix /replay while recording the replay -> same payloads, in the same
    order per topic (the pacing is checked on a fake clock below, not on the wall).
    """
    first, second = tmp_path / 'first.mcap', tmp_path / 'second.mcap'
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        procs.start('rec1', recorder_cmd(first, regex='/rt/.*'))
        procs.start('pub', publisher_cmd(js='/rt/js', js_rate=300, js_count=300, str='/rt/ev',
                                         str_rate=30, str_count=30, wait_timeout=30))
        wait_exit(procs, 'pub', 60)
        assert sent_counts(procs, 'pub') == {'/rt/js': 300, '/rt/ev': 30}
        procs.signal('rec1', signal.SIGINT)
        wait_exit(procs, 'rec1', 30)

        procs.start('rec2', recorder_cmd(second, regex='/replay/.*'))
        wait_for_log(procs, 'rec2', 'recording to', 30)
        procs.start('replay', replay_argv(first, '--prefix', '/replay', '--delay', '0',
                                          '--wait-subscribers', '1', '--wait-timeout', '30'))
        wait_exit(procs, 'replay', 60)
        assert 'published 330 messages on 2 topics' in procs.log('replay')
        procs.signal('rec2', signal.SIGINT)
        wait_exit(procs, 'rec2', 30)
    finally:
        procs.stop_all()

    a, b = by_topic(first), by_topic(second)
    assert set(b) == {'/replay/rt/js', '/replay/rt/ev'}
    for topic in ('/rt/js', '/rt/ev'):
        assert [d for _, _, d in b['/replay' + topic]] == [d for _, _, d in a[topic]], topic


def test_play_paces_messages_by_the_timeline():
    """
    The replay loop on a fake clock.

    Every message is published at (never before) the moment its timeline says, in file order, with
    /clock ticks at the asked period between.
    """
    from types import SimpleNamespace

    from resilient_mas_ros.nodes import replay as rp
    from resilient_mas_ros.recording.mcap_io import RecordedMessage
    from resilient_mas_ros.recording.playback import Timeline

    now = [100.0]
    published, ticks = [], []
    msgs = [RecordedMessage('/a' if k % 3 else '/b', JS, T0 + k * 37_000_000, 0, k, bytes([k]))
            for k in range(30)]

    class Pub:
        def __init__(self, topic):
            self.topic = topic

        def publish(self, data):
            published.append((now[0], self.topic, data))

    fake = SimpleNamespace(pubs={'/a': Pub('/a'), '/b': Pub('/b')},
                           clock_pub=SimpleNamespace(publish=lambda m: None),
                           clock_period=0.05, counts=Counter())
    fake._publish_clock = lambda ns: ticks.append((now[0], ns))
    fake._wait_until = lambda *a: rp.ReplayNode._wait_until(fake, *a)
    reader = SimpleNamespace(messages=lambda topics: iter(msgs))

    def monotonic():   # the fake clock: every reading costs 1 us (a busy wait ends)
        now[0] += 1e-6
        return now[0]

    def sleep(s):
        now[0] += s

    orig = rp.time.monotonic, rp.time.sleep
    rp.time.monotonic, rp.time.sleep = monotonic, sleep
    try:
        tl = Timeline(T0, start_offset=0.1, rate=2.0)
        counts = rp.ReplayNode.play(fake, reader, tl, loop=False)
    finally:
        rp.time.monotonic, rp.time.sleep = orig
    played = [m for m in msgs if m.log_time >= T0 + 100_000_000]
    assert [d for _, _, d in published] == [m.data for m in played]
    assert sum(counts.values()) == len(played)
    for (w, topic, _), m in zip(published, played):
        due = 100.0 + tl.due(m.log_time)
        assert topic == m.topic and due <= w <= due + rp.MIN_SLEEP + 1e-5, (w, due)
    assert [ns for _, ns in ticks] == sorted(ns for _, ns in ticks)
    gaps = np.diff([w for w, _ in ticks])
    assert len(ticks) >= int(tl.due(played[-1].log_time) / 0.05) and np.all(gaps >= 0.05), gaps


@pytest.mark.ros
def test_selection_offset_rate_prefix_and_scenario_clock(probe, ros_env, tmp_path):
    node, spin = probe
    path = tmp_path / 'opt.mcap'
    payloads = synthetic(path, {'/opt/js': [(k * 50_000_000, js_bytes(k)) for k in range(20)],
                                '/opt/other': [(k * 10**8, js_bytes(100 + k)) for k in range(5)]},
                         start_ns=T0 + 200_000_000)
    got, clock = [], []
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    node.create_subscription(JointState, '/r/opt/js', got.append, qos, raw=True)
    node.create_subscription(JointState, '/r/opt/other', got.append, qos, raw=True)
    node.create_subscription(
        Clock, '/clock', lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec), 10)
    proc = subprocess.Popen(
        replay_argv(path, '--topics', '/opt/.*', '--exclude', '.*/other', '--start-offset',
                    '0.5', '--rate', '2', '--clock', '50', '--prefix', '/r', '--delay', '0',
                    '--wait-subscribers', '1'),
        env=ros_env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        spin_until(spin, lambda: proc.poll() is not None, 60, 'the replay to finish')
        spin_until(spin, lambda: len(got) >= 10, 5, '10 replayed messages on /r/opt/js')
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert 'published 10 messages on 1 topics (clock: scenario time)' in out
    assert got == payloads['/opt/js'][10:]     # from 0.5 s on, /opt/other excluded
    assert clock, 'no /clock message received'
    assert clock == sorted(clock) and 0 <= clock[0] and clock[-1] < 5 * 10**9


@pytest.mark.ros
def test_loop_until_interrupted(probe, ros_env, tmp_path):
    node, spin = probe
    path = tmp_path / 'loop.mcap'
    payloads = synthetic(path, {'/loop/js': [(k * 40_000_000, js_bytes(k)) for k in range(5)]})
    got = []
    node.create_subscription(JointState, '/loop/js', got.append, 100, raw=True)
    proc = subprocess.Popen(replay_argv(path, '--loop', '--delay', '0', '--wait-subscribers',
                                        '1'),
                            env=ros_env, cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        spin_until(spin, lambda: len(got) >= 12, 30, 'three passes of a 5-message recording')
        proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:   # where it hangs: faulthandler's stacks on SIGABRT
            proc.send_signal(signal.SIGABRT)
            out, err = proc.communicate(timeout=10)
            raise AssertionError(f'the replay did not exit within 20 s of SIGINT:\n{err[-4000:]}')
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and 'Traceback' not in err, err
    # what it published before the signal, not 0 (the count survives the interruption; the
    # signal can land between the 12th publish and its count: at least 11)
    m = re.search(r'published (\d+) messages on 1 topics', out)
    assert m and int(m.group(1)) >= 11, out
    assert got[:12] == (payloads['/loop/js'] * 3)[:12]


@pytest.mark.parametrize('kind', ['missing', 'empty', 'text', 'directory', 'magic_only'])
def test_bad_input_is_one_line_error(ros_env, tmp_path, kind):
    path = tmp_path / f'{kind}.mcap'
    if kind == 'empty':
        path.write_bytes(b'')
    elif kind == 'text':
        path.write_text('this is not a recording\n')
    elif kind == 'directory':
        path.mkdir()
    elif kind == 'magic_only':
        path.write_bytes(b'\x89MCAP0\r\n')
    res = cli('replay', str(path), env=ros_env)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, res.stderr
    assert 'Traceback' not in res.stderr
    assert lines[-1].startswith('resilient-mas replay: error: '), res.stderr
    assert len([ln for ln in lines if 'error' in ln]) == 1


def test_replay_script_errors_too(ros_env, tmp_path):
    res = subprocess.run([sys.executable, '-m', 'resilient_mas_ros.nodes.replay',
                          str(tmp_path / 'nope.mcap'), '--rate', '0'], env=ros_env, cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and 'Traceback' not in res.stderr
    assert res.stderr.startswith('replay: error: ')


@pytest.mark.ros
def test_truncated_file_plays_with_a_warning(ros_env, tmp_path):
    full = tmp_path / 'full.mcap'
    synthetic(full, {'/cut/js': [(k * 1_000_000, js_bytes(k)) for k in range(400)]},
              flush_every=50)
    data = full.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) // 2])
    res = cli('replay', str(cut), '--delay', '0', '--rate', '10', env=ros_env)
    assert res.returncode == 0, res.stderr
    assert 'Traceback' not in res.stderr
    assert 'warning' in res.stderr and 'truncated' in res.stderr
    n = int(res.stdout.split('published ')[1].split()[0])
    assert 0 < n < 400
