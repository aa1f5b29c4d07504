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
Recorder node as a real process.

Write-then-read with two independent readers, no loss at 5,000 msg/s, SIGTERM (complete file) and
SIGKILL (readable up to the last flush).
"""
import json
import os
import signal
import time

from forked import cli
from mcap.reader import make_reader
import pytest
from recording_helpers import (assert_doctor_clean, by_topic, js_seq, publisher_cmd,
                               recorder_cmd, ROOT, sent_counts, STORE, str_seq, wait_exit,
                               wait_for_log)
from resilient_mas_ros import __version__
from resilient_mas_ros.recording.bag_metadata import parse_qos_yaml
from resilient_mas_ros.recording.mcap_io import RecordingReader
from ros_procs import Procs
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as BagReader
from rosbags.typesys import get_types_from_msg
import yaml

pytestmark = pytest.mark.ros

SCENARIO = ROOT / 'config' / 'paper_theorem3.yaml'


def test_write_then_read(ros_env, tmp_path):
    """
    Three recorders (all topics / a list with source times / regex minus exclude) of one publisher.

    Each file read back by mcap, rosbags and our reader, which must agree.
    """
    design = tmp_path / 'gains.json'
    design.write_text(json.dumps({'K': [[1.0, 2.0]]}))
    files = {k: tmp_path / 'rec' / f'{k}.mcap' for k in ('all', 'list', 'regex')}
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        procs.start('rec_all', recorder_cmd(files['all'], scenario=str(SCENARIO), seed=42,
                                            design_file=str(design), flush_interval=0.3))
        procs.start('rec_list', recorder_cmd(files['list'], source_timestamps=True,
                                             topics="['/test/js', 'test/events']"))
        procs.start('rec_regex', recorder_cmd(files['regex'], regex='/test/.*',
                                              exclude_regex='.*/events'))
        procs.start('pub', publisher_cmd(js='/test/js', js_rate=200, js_count=200,
                                         str='/test/events', str_rate=20, str_count=20,
                                         js_wait_subs=3, str_wait_subs=2, wait_timeout=30))
        wait_exit(procs, 'pub', 60)
        sent = sent_counts(procs, 'pub')
        assert sent == {'/test/js': 200, '/test/events': 20}
        for name in ('rec_all', 'rec_list', 'rec_regex'):
            procs.signal(name, signal.SIGINT)
        for name in ('rec_all', 'rec_list', 'rec_regex'):
            wait_exit(procs, name, 30)
        assert '      200  /test/js' in procs.log('rec_all')   # the exit report
    finally:
        procs.stop_all()

    recorded = {k: by_topic(p) for k, p in files.items()}
    assert {t for t in recorded['all'] if t.startswith('/test/')} == {'/test/js', '/test/events'}
    assert set(recorded['list']) == {'/test/js', '/test/events'}
    assert set(recorded['regex']) == {'/test/js'}
    for k, rec in recorded.items():
        assert [js_seq(d) for _, _, d in rec['/test/js']] == list(range(200)), k
    for k in ('all', 'list'):
        assert [str_seq(d) for _, _, d in recorded[k]['/test/events']] == list(range(20)), k
    # the same payloads whoever recorded them
    assert [d for _, _, d in recorded['list']['/test/js']] == \
        [d for _, _, d in recorded['all']['/test/js']]
    # publish_time: never later than log_time (rosbag2, pymcap-cli doctor): the receive time
    # by default, the DDS source time (at most the receive time) on request
    for k in ('all', 'regex'):
        assert all(p == lt for rec in recorded[k].values() for lt, p, _ in rec), k
    assert all(0 <= lt - p < 2e9 for lt, p, _ in recorded['list']['/test/js'])

    path = files['all']
    with open(path, 'rb') as f:   # the mcap library's own (indexed) reader
        reader = make_reader(f)
        assert reader.get_header().profile == 'ros2'
        summ = reader.get_summary()
        lib = {}
        seqs = {}
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            lib.setdefault(channel.topic, []).append((msg.log_time, msg.publish_time, msg.data))
            seqs.setdefault(channel.topic, []).append(msg.sequence)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = {a.name: bytes(a.data) for a in reader.iter_attachments()}
    assert lib == recorded['all']
    channels = {c.topic: c for c in summ.channels.values()}
    schemas = {s.id: s for s in summ.schemas.values()}
    js = channels['/test/js']
    assert js.message_encoding == 'cdr'
    assert schemas[js.schema_id].name == 'sensor_msgs/msg/JointState'
    assert schemas[js.schema_id].encoding == 'ros2msg'
    qos = parse_qos_yaml(js.metadata['offered_qos_profiles'])
    assert [(q.reliability, q.durability) for q in qos] == [('reliable', 'volatile')]
    for c in channels.values():   # every channel: QoS profiles and type hash, as rosbag2's
        assert c.metadata['topic_type_hash'].startswith('RIHS01_'), c.topic
        assert parse_qos_yaml(c.metadata['offered_qos_profiles']), c.topic
    # sequence: the recorder's count per channel (the publisher's is not delivered)
    assert all(s == list(range(1, len(s) + 1)) for s in seqs.values()), seqs
    for s in summ.schemas.values():   # every schema parses, and as the reference types do
        for name, fields in get_types_from_msg(s.data.decode(), s.name).items():
            assert fields == STORE.fielddefs[name], (s.name, name)

    run = meta['resilient_mas_ros']
    assert run['version'] == __version__ and run['seed'] == '42'
    assert run['scenario'] == str(SCENARIO.resolve())
    assert any('output:=' in a for a in json.loads(run['command_line']))
    assert attachments['scenario.yaml'] == SCENARIO.read_bytes()
    assert attachments['design.json'] == design.read_bytes()
    bag = yaml.safe_load(meta['rosbag2']['serialized_metadata'])
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in bag['topics_with_message_count']}
    assert counts == {t: len(v) for t, v in recorded['all'].items()} | \
        {t: 0 for t in counts if t not in recorded['all']}
    assert bag['version'] == 9 and bag['message_count'] == sum(counts.values())
    assert bag['ros_distro'] == (os.environ.get('ROS_DISTRO') or 'kilted')

    with BagReader(path) as r:   # rosbags (independent rosbag2 implementation)
        got = {}
        for conn, t, data in r.messages():
            got.setdefault(conn.topic, []).append((t, data))
        assert {c.topic: c.msgcount for c in r.connections if c.msgcount} == \
            {t: len(v) for t, v in recorded['all'].items()}
    assert got == {t: [(lt, d) for lt, _, d in v] for t, v in recorded['all'].items()}
    msg = STORE.deserialize_cdr(got['/test/js'][5][1], 'sensor_msgs/msg/JointState')
    assert list(msg.name) == ['j0', 'j1', 'j2'] and msg.position[0] == 5.0
    with AnyReader([path]) as r:   # types from the file's own schemas
        conns = [c for c in r.connections if c.topic == '/test/events']
        assert [json.loads(r.deserialize(d, c.msgtype).data)['seq']
                for c, _, d in r.messages(conns)] == list(range(20))


def test_no_loss_at_5000_per_second(ros_env, tmp_path):
    """
    10,000 JointState paced at 5,000/s from a reliable publisher: the file holds every one.

    The publisher's history and the recorder's subscription (depth 10,000 each) can hold the
    whole stream, so any loss is the recorder's own, however the machine's load delays it.
    How fast it records without loss when the stream outgrows the queues is a figure of
    benchmarks/bench_recorder.py (docs/benchmarks.md), not asserted here: a starved recorder's
    DDS queue (KEEP_LAST, parameter ``depth``) then overflows, which no test on a shared machine
    can rule out.
    """
    out = tmp_path / 'load.mcap'
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        procs.start('rec', recorder_cmd(out, topics="['/load/js']", depth=10000))
        procs.start('pub', publisher_cmd(js='/load/js', js_rate=5000, js_count=10000, burst=50,
                                         depth=10000, wait_timeout=30, ack_timeout=60))
        wait_exit(procs, 'pub', 90)
        sent = sent_counts(procs, 'pub')['/load/js']
        procs.signal('rec', signal.SIGINT)
        wait_exit(procs, 'rec', 60)
    finally:
        procs.stop_all()
    assert sent == 10000
    summary = RecordingReader(out).summary()
    assert summary.complete
    assert summary.topics['/load/js'].count == sent, 'recorder lost messages'


def test_sigterm_completes_sigkill_keeps_flushed(ros_env, tmp_path):
    """
    Two recorders of one stream.

    SIGTERM leaves a complete file, SIGKILL a readable one up to its last flush, which replay plays
    with a warning.
    """
    term, kill = tmp_path / 'term.mcap', tmp_path / 'kill.mcap'
    procs = Procs(ros_env, tmp_path / 'logs')
    try:
        procs.start('rec_term', recorder_cmd(term, regex='/kill/.*', flush_interval=0.25))
        procs.start('rec_kill', recorder_cmd(kill, regex='/kill/.*', flush_interval=0.25))
        procs.start('pub', publisher_cmd(js='/kill/js', js_rate=1000, js_count=20000, burst=10,
                                         wait_subs=2, wait_timeout=30, ack_timeout=1))
        for name in ('rec_term', 'rec_kill'):
            wait_for_log(procs, name, 'recording /kill/js', 30)
        time.sleep(2.0)   # let both record a while, then stop them mid-stream
        t_stop = time.time_ns()
        procs.signal('rec_kill', signal.SIGKILL)
        procs.signal('rec_term', signal.SIGTERM)
        wait_exit(procs, 'rec_term', 30)
        wait_exit(procs, 'rec_kill', 10, expect=-signal.SIGKILL)
        procs.signal('pub', signal.SIGINT)
    finally:
        procs.stop_all()

    full = RecordingReader(term)
    summary = full.summary()
    assert summary.complete and summary.problem == ''
    with open(term, 'rb') as f:
        assert make_reader(f).get_summary().statistics.message_count == summary.message_count
    n_term = summary.topics['/kill/js'].count
    rec = by_topic(term)['/kill/js']
    seqs = [js_seq(d) for _, _, d in rec]
    assert n_term > 0 and seqs == list(range(seqs[0], seqs[0] + n_term))
    n_before = sum(1 for lt, _, _ in rec if lt <= t_stop)   # received before the signals

    cut = RecordingReader(kill)
    seqs = [js_seq(m.data) for m in cut.messages({'/kill/js'})]
    assert cut.problem and not cut.complete, 'a killed recorder cannot have written a footer'
    assert len(seqs) > 0 and seqs == list(range(seqs[0], seqs[0] + len(seqs)))
    # the killed one lost what came after its last flush (0.25 s here; allow 1 s)
    assert len(seqs) >= n_before - 1000, (len(seqs), n_before)
    assert cut.summary().message_count >= len(seqs)

    res = cli('replay', str(kill), '--delay', '0', '--rate', '50', env=ros_env)
    assert res.returncode == 0, res.stderr
    assert 'warning' in res.stderr and 'Traceback' not in res.stderr
    assert 'published' in res.stdout

    # repair: rosbags cannot open the killed recorder's file; after the repair it reads
    # exactly what our reader read from the cut file, and pymcap-cli doctor finds nothing
    with pytest.raises(Exception):
        with BagReader(kill) as r:
            list(r.messages())
    cut_msgs = [(m.topic, m.log_time, m.data) for m in RecordingReader(kill).messages()]
    fixed = tmp_path / 'fixed.mcap'
    res = cli('repair', str(kill), '--out', str(fixed), env=ros_env)
    assert res.returncode == 0 and 'was incomplete' in res.stdout, res.stdout + res.stderr
    with BagReader(fixed) as r:
        assert [(c.topic, t, d) for c, t, d in r.messages()] == cut_msgs
    assert RecordingReader(fixed).summary().complete
    assert_doctor_clean(fixed)
    res = cli('repair', str(kill), env=ros_env)   # in place
    assert res.returncode == 0, res.stderr
    assert RecordingReader(kill).summary().complete
    assert [(m.topic, m.log_time, m.data) for m in RecordingReader(kill).messages()] == cut_msgs


def test_a_parameter_out_of_its_range_is_refused_by_name(ros_env, tmp_path):
    """``depth:=0``: exit 2 at once, the parameter named with its meaning and range, no file."""
    import subprocess

    out = tmp_path / 'never.mcap'
    res = subprocess.run(recorder_cmd(out, depth=0), env=ros_env, capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert 'parameter "depth" (subscription history depth) must be within [1, 1000000]' in \
        res.stderr, res.stderr[-2000:]
    assert 'Traceback' not in res.stderr and not out.exists()
