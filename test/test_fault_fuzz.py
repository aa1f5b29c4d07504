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
Property-based test of the live fault injector with hostile input (hypothesis).

At least 1,000 generated malformed and hostile commands (random text, random JSON, mutated
commands, deep nesting, non-finite and huge numbers, forged signature blocks, oversized
texts) go to the real injector process one after the other: every one is answered by an event
with a reason, in order, with the very verdict (and reason) the core parser gives offline,
and the injector stays alive. Then 100 commands of 10 MB each, ten at a time back to back: every
one is refused before it is decoded, and the injector's resident memory (from /proc) is within
20 MB of what it was before them.
"""
import hashlib
import json
import string
import time

from hypothesis import given, HealthCheck, settings, strategies as st
import pytest
from ros_procs import node_cmd, Procs, ROOT

pytestmark = [pytest.mark.ros]

SCENARIO = str(ROOT / 'config/paper_theorem4.yaml')
EXAMPLES = 1000
BIG = 10 * 1024 * 1024
MEMORY_SLACK_MB = 20.0

_text = st.text(alphabet=st.characters(blacklist_categories=('Cs',)), max_size=200)
_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False, allow_infinity=False)
    | st.text(max_size=20),
    lambda c: st.lists(c, max_size=4) | st.dictionaries(st.text(max_size=8), c, max_size=4),
    max_leaves=12)
_BASE = {'command': 'set', 'agent': 2, 'channel': 'sensor', 'profile': 'bias', 'value': 0.5,
         'components': ['y1']}
_KEYS = list(_BASE) + ['onset', 'duration', 'slope', 'effectiveness', 'id', 'auth', 'seed']


@st.composite
def _mutated(draw):
    cmd = dict(_BASE)
    for _ in range(draw(st.integers(1, 3))):
        key = draw(st.sampled_from(_KEYS) | st.text(max_size=8))
        if draw(st.booleans()) and key in cmd:
            del cmd[key]
        else:
            cmd[key] = draw(_json)
    return json.dumps(cmd)


_number_tokens = st.sampled_from(['NaN', 'Infinity', '-Infinity', '1e999', '-1e400',
                                  '9' * 400, '1' * 5000, '0x10', '01', '.5', '1e-999'])
_numbers = _number_tokens.map(
    lambda t: '{"command": "set", "agent": 1, "channel": "sensor", "profile": "bias", '
              f'"value": {t}}}')
_nesting = st.integers(17, 3000).flatmap(
    lambda k: st.sampled_from(['[' * k + ']' * k, '{"a":' * k + '1' + '}' * k, '[' * k]))
_auth = _json.map(lambda a: json.dumps(dict(_BASE, auth=a)))
_oversized = st.integers(65537, 70000).map(lambda n: '{"command": "clear", "pad": "'
                                           + 'x' * n + '"}')
_words = st.text(alphabet=string.printable, max_size=60)
HOSTILE = st.one_of(_text, _json.map(json.dumps), _mutated(), _numbers, _nesting, _auth,
                    _oversized, _words)


def _sha(text):
    return hashlib.sha256(text.encode()).hexdigest()


def _rss_mb(pid):
    with open(f'/proc/{pid}/status') as fh:
        for line in fh:
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    raise AssertionError(f'no VmRSS for pid {pid}')


@pytest.mark.timeout(900)
def test_hostile_commands_each_answered_memory_flat(ros_env, tmp_path):
    from test_fault_channel import Peer
    from std_msgs.msg import String

    procs = Procs(ros_env, tmp_path / 'logs')
    peer = Peer()
    try:
        proc = procs.start('fault_injector', node_cmd('fault_injector', {'scenario': SCENARIO}))
        peer.listen_events()
        pub = peer.command_publisher()
        sent = []

        def ask(text, timeout=20.0):
            n = len(peer.events)
            pub.publish(String(data=text))
            peer.spin_until(lambda: len(peer.events) > n, timeout,
                            f'the answer to command #{len(sent)} ({text[:80]!r})', procs,
                            ['fault_injector'])
            ev = peer.events[n]
            wire = text.split('\x00', 1)[0]      # a ROS string ends at its first NUL
            if ev['sha256'] != _sha(wire):   # seen once (the 5th 10 MB command got the 4th's
                # answer): say whether the injector answered twice or the answer came twice
                answered = [ln for ln in procs.log('fault_injector').splitlines()
                            if f"sha256 {ev['sha256'][:12]}" in ln]
                raise AssertionError(('answers out of order', ev, text[:80],
                                      f'{sum(e["sha256"] == ev["sha256"] for e in peer.events)} '
                                      'events with that sha received; the injector logged:',
                                      answered, f'events lost: {peer.events_lost[0]}'))
            assert ev['event'] in ('accepted', 'rejected'), ev
            assert isinstance(ev['reason'], str) and ev['reason'], ev
            return ev

        from resilient_mas_ros.core.fault_commands import CommandError, parse_command
        from resilient_mas_ros.core.scenario import load_scenario

        sc = load_scenario(SCENARIO)

        def offline(text):
            """Return the core parser's verdict on the text as the wire carries it (t = 0)."""
            try:
                parse_command(text.split('\x00', 1)[0], sc.plant, sc.num_followers, 0.0)
            except CommandError as exc:
                return 'rejected', str(exc)
            return 'accepted', None

        @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
                  suppress_health_check=list(HealthCheck))
        @given(HOSTILE)
        def hostile(text):
            ev = ask(text)
            verdict, reason = offline(text)
            assert ev['event'] == verdict, (text[:200], ev)
            if reason is not None:
                assert ev['reason'].startswith(reason.split(' (')[0]), (ev['reason'], reason)
            sent.append(ev)

        hostile()
        rejected = [e for e in sent if e['event'] == 'rejected']
        print(f'{len(sent)} hostile commands: {len(rejected)} rejected, '
              f'{len(sent) - len(rejected)} accepted (valid by chance)')
        assert len(sent) >= EXAMPLES
        assert len(rejected) >= len(sent) // 2, 'the generator is not hostile enough'
        assert proc.poll() is None, procs.log('fault_injector')[-2000:]

        # 100 commands of 10 MB, ten at a time back to back (the writer keeps all: they queue
        # in the injector's reader): refused unread; memory back within 20 MB (without the
        # command reader's own history policy, config/fastdds_team.xml, +790 MB)
        time.sleep(0.5)
        before = _rss_mb(proc.pid)
        peak = before
        for burst in range(10):
            n = len(peer.events)
            texts = ['{"command": "clear", "id": "big-%03d", "pad": "' % (10 * burst + i)
                     + 'z' * BIG + '"}' for i in range(10)]
            for text in texts:
                pub.publish(String(data=text))
            peer.spin_until(lambda: len(peer.events) >= n + 10, 120,
                            f'the answers to the 10 MB commands of burst {burst}', procs,
                            ['fault_injector'])
            for text, ev in zip(texts, peer.events[n:n + 10]):
                assert ev['sha256'] == _sha(text), ('answers out of order', ev)
                assert ev['event'] == 'rejected' and 'too long' in ev['reason'], ev
                assert ev['size'] == len(text) and len(ev['command']) <= 1000
            peak = max(peak, _rss_mb(proc.pid))
        time.sleep(0.5)
        after = _rss_mb(proc.pid)
        print(f'injector RSS: {before:.1f} MB before 100 x 10 MB (bursts of 10), peak {peak:.1f}, '
              f'after {after:.1f} MB')
        assert after - before <= MEMORY_SLACK_MB, (before, peak, after)
        ev = ask(json.dumps(dict(_BASE, id='still-alive')))
        assert ev['event'] == 'accepted', ev
    finally:
        peer.close()   # before the team: ros_peer.Peer.close
        procs.stop_all()
