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

"""Signing of fault commands and fault sets (core, no ROS): canonical JSON, HMAC, windows."""
import json
import os
import stat

import pytest
from resilient_mas_ros.core.fault_auth import (
    AuthError, canonical_json, check_signature, CommandVerifier, FaultSetVerifier,
    generate_key_file, KeyFileError, load_key, MIN_KEY_BYTES, sign, strip_auth
)

KEY = b'0123456789abcdef0123456789abcdef'
CMD = {'command': 'set', 'agent': 2, 'channel': 'sensor', 'profile': 'bias', 'value': 0.5,
       'components': ['y1'], 'id': 'c1'}


def test_canonical_json_is_order_free_compact_and_finite_only():
    a = canonical_json({'b': 1, 'a': [1.5, 'é']})
    assert a == '{"a":[1.5,"é"],"b":1}'
    assert canonical_json({'a': [1.5, 'é'], 'b': 1}) == a
    with pytest.raises(ValueError):
        canonical_json({'x': float('nan')})


def test_signature_is_hmac_sha256_of_the_canonical_json():
    import hashlib
    import hmac

    s = sign(CMD, KEY, ts=100.0, nonce='00112233aabbccdd')
    body = dict(s, auth={'ts': 100.0, 'nonce': '00112233aabbccdd'})
    want = hmac.new(KEY, canonical_json(body).encode(), hashlib.sha256).hexdigest()
    assert s['auth']['sig'] == want
    assert check_signature(s, KEY) == (100.0, '00112233aabbccdd')
    # key order and whitespace of the wire text do not matter
    again = json.loads(json.dumps(s, indent=3, sort_keys=False))
    assert check_signature(again, KEY)[0] == 100.0
    assert strip_auth(s) == CMD and 'auth' not in CMD


@pytest.mark.parametrize('mutate,reason', [
    (lambda s: strip_auth(s), 'unsigned'),
    (lambda s: dict(s, value=0.6), 'bad signature'),
    (lambda s: dict(s, agent=3), 'bad signature'),
    (lambda s: dict(s, extra=1), 'bad signature'),
    (lambda s: dict(s, auth=dict(s['auth'], ts=s['auth']['ts'] + 1)), 'bad signature'),
    (lambda s: dict(s, auth=dict(s['auth'], nonce='ffffffffffffffff')), 'bad signature'),
    (lambda s: dict(s, auth=dict(s['auth'], sig='00' * 32)), 'bad signature'),
    (lambda s: dict(s, auth='x'), 'malformed signature block'),
    (lambda s: dict(s, auth={'ts': 1.0, 'nonce': 'aaaaaaaa'}), 'malformed signature block'),
    (lambda s: dict(s, auth=dict(s['auth'], ts='now')), 'ts must be a number'),
    (lambda s: dict(s, auth=dict(s['auth'], nonce='short')), 'nonce must be a string'),
    (lambda s: dict(s, auth=dict(s['auth'], sig=7)), 'sig must be a hex string'),
])
def test_tampering_is_detected(mutate, reason):
    s = sign(CMD, KEY, ts=100.0)
    with pytest.raises(AuthError, match=reason):
        check_signature(mutate(s), KEY)


def test_wrong_key_is_a_bad_signature():
    with pytest.raises(AuthError, match='bad signature'):
        check_signature(sign(CMD, b'another key, 16+ bytes'), KEY)


def test_command_verifier_window_and_replay():
    now = [1000.0]
    v = CommandVerifier(KEY, window=30.0, clock=lambda: now[0])
    s = sign(CMD, KEY, ts=1000.0)
    assert v.verify(s) == CMD
    with pytest.raises(AuthError, match='replayed nonce'):
        v.verify(s)
    with pytest.raises(AuthError, match='stale timestamp'):
        v.verify(sign(CMD, KEY, ts=969.0))
    with pytest.raises(AuthError, match='stale timestamp'):
        v.verify(sign(CMD, KEY, ts=1031.0))          # from the future too
    assert v.verify(sign(CMD, KEY, ts=1029.0)) == CMD
    # a nonce is remembered while its command could still pass the timestamp check ...
    now[0] = 1055.0
    with pytest.raises(AuthError, match='replayed nonce'):
        v.verify(sign(CMD, KEY, ts=1029.0, nonce=s['auth']['nonce']))
    # ... and forgotten after (the timestamp check alone refuses such a replay then)
    now[0] = 1100.0
    with pytest.raises(AuthError, match='stale'):
        v.verify(s)
    v.verify(sign(CMD, KEY, ts=1100.0))
    assert s['auth']['nonce'] not in v._seen
    with pytest.raises(ValueError):
        CommandVerifier(KEY, window=0)


def test_a_command_signed_before_the_verifier_came_up_is_refused():
    """A captured command replayed into a restarted injector, or a new run with the same key."""
    now = [1000.0]
    captured = sign(CMD, KEY, ts=995.0)
    old = CommandVerifier(KEY, clock=lambda: 996.0, not_before=990.0)   # up since t = 990
    assert old.verify(captured) == CMD
    restarted = CommandVerifier(KEY, window=30.0, clock=lambda: now[0])      # up at t = 1000
    with pytest.raises(AuthError, match=r'signed 5\.0 s before this injector came up'):
        restarted.verify(captured)
    assert restarted.verify(sign(CMD, KEY, ts=1000.0)) == CMD


def test_a_verifier_of_one_run_takes_only_commands_bound_to_it():
    """Two runs with one key file, both going on: a command of run A replayed into run B."""
    clock = (lambda: 1000.0)
    run_a = sign(CMD, KEY, ts=1000.0, run='a1b2')
    assert run_a['auth']['run'] == 'a1b2'
    assert check_signature(run_a, KEY)[0] == 1000.0
    b = CommandVerifier(KEY, clock=clock, not_before=990.0, run='c3d4')
    with pytest.raises(AuthError, match=r'for run a1b2, not this run \(c3d4\): a replay'):
        b.verify(run_a)
    with pytest.raises(AuthError, match=r'not bound to this run \(c3d4\)'):
        b.verify(sign(CMD, KEY, ts=1000.0))
    assert b.verify(sign(CMD, KEY, ts=1000.0, run='c3d4')) == CMD
    # the run is signed: changing it breaks the signature
    forged = json.loads(json.dumps(run_a))
    forged['auth']['run'] = 'c3d4'
    with pytest.raises(AuthError, match='bad signature'):
        b.verify(forged)
    # a verifier of no particular run takes a bound command too (its own checks still apply)
    assert CommandVerifier(KEY, clock=clock, not_before=990.0).verify(run_a) == CMD
    for bad in ('', 7, 'x' * 65):
        odd = json.loads(json.dumps(run_a))
        odd['auth']['run'] = bad
        with pytest.raises(AuthError, match='run must be a string'):
            b.verify(odd)


def test_a_follower_of_one_run_takes_only_fault_sets_bound_to_it():
    """Run B's signed fault sets replayed onto run A's follower topics (one key file)."""
    fs = {'agent': 2, 'seq': 3, 'faults': {'sensor': [], 'actuator': []}}
    a = FaultSetVerifier(KEY, 2, run='ra')
    with pytest.raises(AuthError, match=r'fault set of run rb, not of this run \(ra\)'):
        a.verify(sign(fs, KEY, ts=10.0, run='rb'))
    with pytest.raises(AuthError, match=r'fault set not bound to this run \(ra\)'):
        a.verify(sign(fs, KEY, ts=11.0))
    assert a.verify(sign(fs, KEY, ts=12.0, run='ra')) == fs
    assert FaultSetVerifier(KEY, 2).verify(sign(fs, KEY, ts=13.0, run='rb')) == fs


def test_fault_set_verifier_agent_and_order():
    v = FaultSetVerifier(KEY, agent=2)
    fs = {'agent': 2, 'seq': 1, 'faults': {'sensor': [], 'actuator': []}}
    s1 = sign(fs, KEY, ts=10.0)
    assert v.verify(s1) == fs
    with pytest.raises(AuthError, match='a replay'):
        v.verify(s1)                                  # the same set again
    with pytest.raises(AuthError, match='a replay'):
        v.verify(sign(dict(fs, seq=0), KEY, ts=9.0))  # an older one
    with pytest.raises(AuthError, match="agent 1 on follower 2's topic"):
        v.verify(sign(dict(fs, agent=1, seq=5), KEY, ts=11.0))
    with pytest.raises(AuthError, match='bad signature'):
        v.verify(dict(sign(dict(fs, seq=2), KEY, ts=12.0), faults={'sensor': [1]}))
    with pytest.raises(AuthError, match='unsigned'):
        v.verify(dict(fs, seq=3))
    assert v.verify(sign(dict(fs, seq=2), KEY, ts=12.0))['seq'] == 2
    # a restarted injector (seq from 0 again) signs later: accepted
    assert v.verify(sign(dict(fs, seq=0), KEY, ts=20.0))['seq'] == 0


def test_key_files(tmp_path):
    p = tmp_path / 'fault.key'
    key = generate_key_file(p)
    assert stat.S_IMODE(p.stat().st_mode) == 0o600
    assert load_key(p) == key and len(key) == 64
    with pytest.raises(KeyFileError, match='exists'):
        generate_key_file(p)
    os.chmod(p, 0o640)
    with pytest.raises(KeyFileError, match=r'readable by group or others \(mode 0640\): '
                       r'chmod 600'):
        load_key(p)
    os.chmod(p, 0o604)
    with pytest.raises(KeyFileError, match='readable by group or others'):
        load_key(p)
    short = tmp_path / 'short.key'
    short.write_text('abc\n')
    os.chmod(short, 0o600)
    with pytest.raises(KeyFileError, match=f'at least {MIN_KEY_BYTES} needed'):
        load_key(short)
    with pytest.raises(KeyFileError, match='cannot read fault key file'):
        load_key(tmp_path / 'missing.key')
    with pytest.raises(KeyFileError, match='not a regular file'):
        os.chmod(tmp_path, 0o700)
        load_key(tmp_path)


def test_key_id_names_a_key_and_tells_nothing_else():
    """The same key gives the same 12-digit id; another key another; the key is not in it."""
    from resilient_mas_ros.core.fault_auth import key_id

    a, b = b'0123456789abcdef' * 4, b'fedcba9876543210' * 4
    assert key_id(a) == key_id(bytes(a)) and len(key_id(a)) == 12
    assert key_id(a) != key_id(b)
    assert int(key_id(a), 16) >= 0 and key_id(a) not in a.decode()
