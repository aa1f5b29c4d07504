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

"""Helpers of the recorder/replay tests: commands, waits with messages, reading files back."""
import json
import subprocess
import sys
import time

from paths import ROOT
from resilient_mas_ros.recording.mcap_io import RecordingReader
from ros_procs import node_cmd
from rosbags.typesys import get_typestore, Stores

PUBLISHER = ROOT / 'test' / 'helpers' / 'pub_joint_states.py'
STORE = get_typestore(Stores.ROS2_KILTED)


def recorder_cmd(output, **params):
    """Return the argv of the recorder writing ``output`` with ``-p key:=value`` parameters."""
    return node_cmd('recorder', dict(params, output=str(output)))


def publisher_cmd(**opts):
    """
    Return the argv of test/helpers/pub_joint_states.py.

    ``js_rate=5`` becomes ``--js-rate 5``.
    """
    argv = [sys.executable, str(PUBLISHER)]
    for k, v in opts.items():
        argv += [f'--{k.replace("_", "-")}', str(v)]
    return argv


def wait_for_log(procs, name, text, timeout):
    """Wait until process ``name``'s log contains ``text``; assert naming what did not happen."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if text in procs.log(name):
            return
        if not procs.alive(name):
            break
        time.sleep(0.05)
    raise AssertionError(f'{name} did not log {text!r} within {timeout} s '
                         f'(alive: {procs.alive(name)}); log tail:\n{procs.log(name)[-2000:]}')


def wait_exit(procs, name, timeout, expect=0):
    """Wait for ``name`` to exit with status ``expect``; assert with its log otherwise."""
    code = procs.wait([name], timeout)[name]
    assert code == expect, f'{name} exited with {code}, expected {expect}:\n' \
        + procs.log(name)[-3000:]
    return code


def sent_counts(procs, name, with_elapsed=False):
    """``{topic: sent}`` (and the seconds it took) from the publisher's last output line."""
    for line in reversed(procs.log(name).splitlines()):
        if line.startswith('{"sent"'):
            d = json.loads(line)
            return (d['sent'], d['elapsed']) if with_elapsed else d['sent']
    raise AssertionError(f'{name} printed no sent counts:\n{procs.log(name)[-2000:]}')


def by_topic(path, topics=None):
    """``{topic: [(log_time, publish_time, data), ...]}`` in file order (our reader)."""
    out = {}
    for m in RecordingReader(path).messages(topics):
        out.setdefault(m.topic, []).append((m.log_time, m.publish_time, m.data))
    return out


def js_seq(data):
    """Sequence number the test publisher put into a JointState (``header.frame_id``)."""
    return int(STORE.deserialize_cdr(data, 'sensor_msgs/msg/JointState').header.frame_id)


def str_seq(data):
    """Sequence number of a test publisher String (JSON ``{"seq": n}``)."""
    return json.loads(STORE.deserialize_cdr(data, 'std_msgs/msg/String').data)['seq']


def assert_doctor_clean(path):
    """``pymcap-cli doctor`` (the MCAP checker from PyPI) finds 0 errors and 0 warnings."""
    import tools
    exe = tools.executable('pymcap-cli')
    res = subprocess.run([exe, 'doctor', '--format', 'jsonl', str(path)], capture_output=True,
                         text=True, timeout=300)
    lines = [json.loads(ln) for ln in res.stdout.splitlines() if ln.startswith('{')]
    summary = [d for d in lines if d.get('type') == 'summary']
    assert summary, f'pymcap-cli doctor gave no summary:\n{res.stdout[-2000:]}{res.stderr[-2000:]}'
    bad = [d for d in lines if d.get('type') == 'finding'
           and d.get('severity') in ('error', 'warning')]
    assert summary[-1]['errors'] == 0 and summary[-1]['warnings'] == 0, \
        f'{path}: {summary[-1]}; first findings: {bad[:5]}'
    assert summary[-1]['complete'], summary[-1]
    return summary[-1]
