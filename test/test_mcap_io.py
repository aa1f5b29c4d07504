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
The recording layer without ROS: schema text, QoS YAML, MCAP write-then-read, truncation.

Independent checks: message definitions against rosbags' bundled ROS 2 (kilted) type store,
files against the mcap library's own reader and rosbags' rosbag2 readers.
"""
import json
import threading

from mcap.reader import make_reader
import numpy as np
import pytest
from resilient_mas_ros import __version__
from resilient_mas_ros.recording import msgdef
from resilient_mas_ros.recording.bag_metadata import (bag_metadata, metadata_file_yaml,
                                                      OfferedQos, parse_qos_yaml, qos_yaml)
from resilient_mas_ros.recording.cdr import cdr_string, cdr_string_bytes
from resilient_mas_ros.recording.mcap_io import (RecordingError, RecordingReader,
                                                 RecordingWriter, ROSBAG2_METADATA,
                                                 ROSBAG2_METADATA_KEY, RUN_METADATA)
from resilient_mas_ros.recording.playback import (PlaybackError, remap, run_start_ns,
                                                  select_topics, Timeline)
from resilient_mas_ros.recording.queue_writer import QueueWriter
from rosbags.rosbag2 import Reader as BagReader
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import get_types_from_msg, get_typestore, Stores
import yaml

STORE = get_typestore(Stores.ROS2_KILTED)
JS = 'sensor_msgs/msg/JointState'
STR = 'std_msgs/msg/String'
RELIABLE = OfferedQos('unknown', 0, 'reliable', 'volatile')
LATCHED = OfferedQos('keep_last', 1, 'reliable', 'transient_local', lifespan_ns=10**10)


def js_bytes(seq):
    Time = STORE.types['builtin_interfaces/msg/Time']
    Header = STORE.types['std_msgs/msg/Header']
    JointState = STORE.types[JS]
    msg = JointState(header=Header(stamp=Time(sec=seq, nanosec=7), frame_id=str(seq)),
                     name=['a', 'b'], position=np.array([float(seq), 1.0]),
                     velocity=np.array([], dtype=float), effort=np.array([], dtype=float))
    return bytes(STORE.serialize_cdr(msg, JS))


def str_bytes(text):
    return bytes(STORE.serialize_cdr(STORE.types[STR](data=text), STR))


# -- message definitions -----------------------------------------------------------------------

@pytest.mark.parametrize('type_name', [JS, STR, 'rosgraph_msgs/msg/Clock',
                                       'geometry_msgs/msg/PoseArray', 'std_msgs/msg/Int64',
                                       'rcl_interfaces/msg/Log'])
def test_definition_parses_like_the_reference_type_store(type_name):
    text = msgdef.full_text(type_name)
    types = get_types_from_msg(text, type_name)
    assert type_name in types
    for name, fields in types.items():
        assert fields == STORE.fielddefs[name], name


def test_definition_layout_matches_rosbag2():
    text = msgdef.full_text(JS)
    parts = msgdef.split_full_text(text)
    assert parts[0][0] is None and 'float64[] position' in parts[0][1]
    # sorted, depth first, each dependency once, names as written in the .msg files
    assert [p[0] for p in parts[1:]] == ['std_msgs/Header', 'builtin_interfaces/Time']
    root = msgdef.msg_file(JS).read_text()
    assert text.startswith(root + '\n' + '=' * 80 + '\nMSG: std_msgs/Header\n')
    assert text.count('=' * 80 + '\n') == 2
    assert text.endswith(msgdef.msg_file('builtin_interfaces/msg/Time').read_text())


def test_definition_errors():
    with pytest.raises(msgdef.DefinitionNotFoundError, match='no definition'):
        msgdef.full_text('no_such_pkg/msg/Thing')
    with pytest.raises(msgdef.DefinitionNotFoundError, match='not of the form'):
        msgdef.full_text('JointState')
    assert msgdef.dependencies('Header h\nint32 x\nuint8 A=1\n# geometry_msgs/Pose p\n',
                               'std_msgs') == ['std_msgs/Header']


# -- QoS and rosbag2 metadata ------------------------------------------------------------------

def test_qos_yaml_is_rosbag2_version_9():
    text = qos_yaml([RELIABLE])
    assert text.splitlines()[:5] == ['- history: unknown', '  depth: 0',
                                     '  reliability: reliable', '  durability: volatile',
                                     '  deadline:']
    assert '    sec: 9223372036\n    nsec: 854775807' in text   # RMW_DURATION_INFINITE
    assert parse_qos_yaml(text) == [RELIABLE]
    assert parse_qos_yaml(qos_yaml([RELIABLE, LATCHED])) == [RELIABLE, LATCHED]
    ref = parse_qos(text)[0]   # rosbags' parser of rosbag2 metadata
    assert (ref.reliability.name, ref.durability.name, ref.history.name) == \
        ('RELIABLE', 'VOLATILE', 'UNKNOWN')
    assert (ref.deadline.sec, ref.deadline.nsec) == (9223372036, 854775807)
    assert qos_yaml([]) == '[]'


# -- write then read ---------------------------------------------------------------------------

def write_sample(path, n=300, flush_every=50):
    """Return a recording with two topics; returns the written (topic, log, pub, data) in order."""
    written = []
    with RecordingWriter(path) as w:
        w.add_run_info({'version': __version__, 'seed': 3},
                       [('scenario.yaml', 'application/yaml', b'name: demo\n')])
        cj = w.add_topic('/js', JS, msgdef.full_text(JS), [RELIABLE], 'RIHS01_' + 'ab' * 32)
        cs = w.add_topic('/mas/start', STR, msgdef.full_text(STR), [LATCHED])
        assert w.add_topic('/js', JS, '', []) == cj          # registered once
        start = {'start_ns': 1_000_000_500_000_000, 'dt_ns': 10_000_000}
        w.write(cs, 1_000_000_000_000_000, 999, str_bytes(json.dumps(start)))
        written.append(('/mas/start', 1_000_000_000_000_000, 999,
                        str_bytes(json.dumps(start))))
        for k in range(n):
            t = 1_000_000_000_000_000 + (k + 1) * 10_000_000
            data = js_bytes(k)
            w.write(cj, t, t - 5, data, sequence=k + 1)
            written.append(('/js', t, t - 5, data))
            if (k + 1) % flush_every == 0:
                w.flush()
    return written


def test_write_then_read_with_three_readers(tmp_path):
    path = tmp_path / 'run.mcap'
    written = write_sample(path)

    ours = RecordingReader(path)
    got = [(m.topic, m.log_time, m.publish_time, m.data) for m in ours.messages()]
    assert got == written and ours.problem == '' and ours.complete

    with open(path, 'rb') as f:
        reader = make_reader(f)
        assert reader.get_header().profile == 'ros2'
        summ = reader.get_summary()
        assert {s.name: s.encoding for s in summ.schemas.values()} == {JS: 'ros2msg',
                                                                       STR: 'ros2msg'}
        ch = {c.topic: c for c in summ.channels.values()}
        assert ch['/js'].message_encoding == 'cdr'
        assert ch['/js'].metadata['topic_type_hash'].startswith('RIHS01_')
        assert parse_qos_yaml(ch['/mas/start'].metadata['offered_qos_profiles']) == [LATCHED]
        lib = [(c.topic, m.log_time, m.publish_time, m.data)
               for _, c, m in reader.iter_messages(log_time_order=False)]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        att = {a.name: a.data for a in reader.iter_attachments()}
    assert lib == written
    assert meta[RUN_METADATA]['seed'] == '3' and att['scenario.yaml'] == b'name: demo\n'
    bag = yaml.safe_load(meta[ROSBAG2_METADATA][ROSBAG2_METADATA_KEY])
    assert bag['version'] == 9 and bag['storage_identifier'] == 'mcap'
    assert bag['message_count'] == len(written)
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in bag['topics_with_message_count']}
    assert counts == {'/js': 300, '/mas/start': 1}
    assert bag['starting_time']['nanoseconds_since_epoch'] == written[0][1]
    assert bag['duration']['nanoseconds'] == written[-1][1] - written[0][1]

    with BagReader(path) as r:   # rosbags' reader of a single .mcap file
        assert r.message_count == len(written)
        rb = [(c.topic, t, d) for c, t, d in r.messages()]
        for c in r.connections:
            get_types_from_msg(c.msgdef.data, c.msgtype)
    assert sorted(rb) == sorted((t, lt, d) for t, lt, _, d in written)

    summary = ours.summary()
    assert summary.complete and summary.message_count == len(written)
    assert summary.topics['/js'].count == 300 and summary.run_info['version'] == __version__
    assert summary.topics['/js'].offered_qos == [RELIABLE]


def test_rosbag2_directory_with_metadata_yaml(tmp_path):
    """Our rosbag2 metadata, as metadata.yaml next to the file, is a valid rosbag2 bag dir."""
    bagdir = tmp_path / 'bag'
    bagdir.mkdir()
    written = write_sample(bagdir / 'run.mcap', n=40)
    summary = RecordingReader(bagdir / 'run.mcap').summary()
    meta = yaml.safe_load(summary.metadata[ROSBAG2_METADATA][ROSBAG2_METADATA_KEY])
    (bagdir / 'metadata.yaml').write_text(metadata_file_yaml(meta))
    with BagReader(bagdir) as r:
        assert r.message_count == len(written)
        conns = {c.topic: c for c in r.connections}
        assert conns['/js'].msgcount == 40
        assert conns['/js'].digest == 'RIHS01_' + 'ab' * 32
        assert conns['/mas/start'].ext.offered_qos_profiles[0].durability.name == \
            'TRANSIENT_LOCAL'
        assert len(list(r.messages())) == len(written)
    assert bag_metadata([], 'x.mcap', 0, 0)['message_count'] == 0


# -- truncated and bad files -------------------------------------------------------------------

def test_truncated_files_read_a_prefix_never_raise(tmp_path):
    path = tmp_path / 'full.mcap'
    written = write_sample(path, n=200, flush_every=20)
    data = path.read_bytes()
    best = 0
    for cut in list(range(8, len(data), max(1, len(data) // 97))) + [len(data) - 1]:
        part = tmp_path / 'cut.mcap'
        part.write_bytes(data[:cut])
        reader = RecordingReader(part)
        got = [(m.topic, m.log_time, m.publish_time, m.data) for m in reader.messages()]
        assert got == written[:len(got)], cut
        assert reader.problem and not reader.complete
        summary = reader.summary()
        assert summary.message_count == len(got) and not summary.complete
        best = max(best, len(got))
    assert best >= len(written) - 20   # at most one flush interval is lost


def test_bad_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        RecordingReader(tmp_path / 'missing.mcap')
    (tmp_path / 'empty.mcap').write_bytes(b'')
    with pytest.raises(RecordingError, match='empty'):
        RecordingReader(tmp_path / 'empty.mcap')
    (tmp_path / 'text.mcap').write_text('name: not an mcap\n')
    with pytest.raises(RecordingError, match='not an MCAP file'):
        RecordingReader(tmp_path / 'text.mcap')
    with pytest.raises(RecordingError, match='directory'):
        RecordingReader(tmp_path)


# -- CDR, playback logic, queue writer ---------------------------------------------------------

def test_cdr_string():
    assert cdr_string(str_bytes('{"start_ns": 5}')) == '{"start_ns": 5}'
    assert cdr_string(str_bytes('')) == ''
    with pytest.raises(ValueError):
        cdr_string(b'\x00\x01\x00\x00\xff\x00\x00\x00abc')


def test_cdr_string_bytes_never_trusts_the_declared_length():
    """The text in place: exact for a real message, cut to what is there, empty when short."""
    for text in ('{"start_ns": 5}', '', 'ü' * 40):
        raw = str_bytes(text)
        assert bytes(cdr_string_bytes(raw)) == text.encode() == cdr_string(raw).encode()
    big_endian = b'\x00\x00\x00\x00\x00\x00\x00\x04abc\x00'
    assert bytes(cdr_string_bytes(big_endian)) == b'abc'
    lying = b'\x00\x01\x00\x00\xff\xff\xff\x7fabcd'     # declares 2 GB, holds 4 bytes
    assert bytes(cdr_string_bytes(lying)) == b'abc'
    assert bytes(cdr_string_bytes(b'\x00\x01\x00')) == b''


def test_playback_logic(tmp_path):
    assert select_topics(['/a/x', '/a/y', '/b'], r'/a/.*', r'.*/y') == ['/a/x']
    assert select_topics(['/a', '/b'], '', '') == ['/a', '/b']
    with pytest.raises(PlaybackError, match='--topics'):
        select_topics(['/a'], '(')
    assert remap('/js', '/replay') == '/replay/js' == remap('/js', 'replay/')
    assert remap('/js', '') == '/js'
    tl = Timeline(1_000, start_offset=0.5, rate=2.0)
    assert tl.skip(1_000) and not tl.skip(500_001_000)
    assert tl.due(500_001_000) == 0.0 and tl.due(2_500_001_000) == pytest.approx(1.0)
    assert tl.clock(1.0) == 2_500_001_000
    assert Timeline(0, run_start_ns=10**9).clock(0.25) == 0          # before the run start
    assert Timeline(2 * 10**9, run_start_ns=10**9).clock(0.5) == 1_500_000_000
    with pytest.raises(PlaybackError, match='rate'):
        Timeline(0, rate=0)
    path = tmp_path / 'r.mcap'
    write_sample(path, n=3)
    assert run_start_ns(RecordingReader(path).messages()) == 1_000_000_500_000_000


def test_queue_writer_drains_on_close(tmp_path):
    path = tmp_path / 'q.mcap'
    qw = QueueWriter(RecordingWriter(path), flush_interval=0.05)
    cid = qw.add_topic('/js', JS, msgdef.full_text(JS), [RELIABLE])
    payload = js_bytes(1)

    def producer(offset):
        for k in range(2000):
            qw.put(cid, offset + k, offset + k, payload)

    threads = [threading.Thread(target=producer, args=(i * 10**6,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert qw.close() == {'/js': 6000}
    assert RecordingReader(path).summary().topics['/js'].count == 6000
    with RecordingWriter(tmp_path / 'x.mcap') as w, pytest.raises(ValueError):
        QueueWriter(w, flush_interval=0)


@pytest.mark.parametrize('n_names,n_pos', [(4, 4), (0, 0), (1, 3), (9, 9)])
def test_cdr_joint_state_decodes_what_rclpy_serializes(n_names, n_pos):
    """The ROS-free JointState decoder returns rclpy's stamp, names and exact positions."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from resilient_mas_ros.recording.cdr import cdr_joint_state

    rng = np.random.default_rng(n_names * 10 + n_pos)
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_700_000_123, 987_654_321
    msg.header.frame_id = 'theorem4' if n_names % 2 else ''
    msg.name = [f'joint/{i}' * (i + 1) for i in range(n_names)]
    msg.position = rng.standard_normal(n_pos).tolist()
    msg.velocity = [1.5] * (n_pos % 2)
    got = cdr_joint_state(serialize_message(msg))
    assert got.stamp_ns == 1_700_000_123 * 10**9 + 987_654_321
    assert got.frame_id == msg.header.frame_id and got.name == tuple(msg.name)
    assert np.array_equal(got.position, np.asarray(msg.position, dtype=float))
    with pytest.raises(ValueError):
        data = serialize_message(msg)
        cdr_joint_state(data[:len(data) // 2] if n_pos else b'\x00\x01')


@pytest.mark.parametrize('frame_id,names', [('theorem4', ['y1', 'y1_dot', 'y2', 'y2_dot']),
                                            ('', ['a']), ('xyz', []),
                                            ('ab', ['q' * 7, 'rrr', 's']), ('', ['y1', 'y1_dot'])])
def test_joint_state_layout_reads_what_rclpy_serializes_and_nothing_else(frame_id, names):
    """
    The hot-path reader of a fixed-layout stream agrees with the full decoder on every sample.

    Stamps and values as rclpy serializes them (its alignment padding is not zeroed, so each
    sample is a fresh serialization); another frame_id, other names, a truncated or big-endian
    sample give None (the caller then decodes in full).
    """
    from rclpy.serialization import serialize_message

    from resilient_mas_ros.nodes.messages import JointStateBuffer
    from resilient_mas_ros.recording.cdr import cdr_joint_state, JointStateLayout

    rng = np.random.default_rng(len(names))
    buf = JointStateBuffer(names, frame_id)
    layout = JointStateLayout(frame_id, names)
    for _ in range(50):
        stamp = int(rng.integers(0, 2**31 * 10**9))
        values = rng.standard_normal(len(names))
        data = serialize_message(buf.fill(values, stamp))
        full = cdr_joint_state(data)
        want = (full.stamp_ns, tuple(full.position))
        assert layout.read(data) == (stamp, tuple(values)) == want
    assert JointStateLayout(frame_id + 'x', names).read(data) is None
    assert JointStateLayout(frame_id, names + ['z']).read(data) is None
    assert layout.read(data[:12]) is None
    if names:
        assert layout.read(data[:layout._values_at + 4]) is None
    assert layout.read(data[:1] + b'\x00' + data[2:]) is None      # big-endian header
