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

"""Fault-injection commands: parsing and validation (plain pytest, no ROS)."""
import json

from paths import ROOT
import pytest
from resilient_mas_ros.core.fault_commands import (
    ClearCommand, command_id, CommandError, parse_command, SetCommand
)
from resilient_mas_ros.core.plant import two_mass_spring
from resilient_mas_ros.core.scenario import load_scenario

PLANT = two_mass_spring()      # states y1, y1_dot, y2, y2_dot; one input
N = 4
NOW = 5.0


def _set(**kw):
    d = {'command': 'set', 'agent': 2, 'channel': 'sensor', 'profile': 'bias', 'value': 0.5,
         'components': ['y1']}
    d.update(kw)
    return json.dumps({k: v for k, v in d.items() if v is not _DROP})


_DROP = object()

# (command text, substring the reason must contain)
MALFORMED = [
    ('', 'empty command'),
    ('   ', 'empty command'),
    ('{"command": "set", ', 'not valid JSON'),
    ('not json', 'not valid JSON'),
    ('[1, 2, 3]', 'must be a JSON object, got a JSON array'),
    ('"set"', 'got a JSON string'),
    ('42', 'got a JSON number'),
    ('null', 'got a JSON null'),
    ('{}', "missing 'command'"),
    ('{"command": "explode"}', "unknown command 'explode'"),
    ('{"command": 3}', 'unknown command 3'),
    (_set(agent=_DROP), "set needs 'agent'"),
    (_set(channel=_DROP), "set needs 'channel'"),
    (_set(agent=0), 'agent 0 out of range: followers are 1..4'),
    (_set(agent=5), 'agent 5 out of range'),
    (_set(agent=-1), 'agent -1 out of range'),
    (_set(agent=True), 'agent must be an integer'),
    (_set(agent=2.0), 'agent must be an integer'),
    (_set(agent='2'), 'agent must be an integer'),
    (_set(agent='all'), 'agent must be an integer'),
    (_set(channel='plant'), "channel must be one of ['sensor', 'actuator']"),
    (_set(profile='gremlin'), 'profile must be one of'),
    (_set(profile=_DROP), 'profile must be one of'),
    (_set(value=_DROP), "needs parameter 'value'"),
    (_set(value='big'), 'value must be a number'),
    (_set(value=True), 'value must be a number'),
    (_set(value=[0.1, 0.2]), 'value has 2 entries but 1 components are selected'),
    (_set(components=['y9']), "unknown component 'y9'"),
    (_set(components=[4]), 'component 4 out of range'),
    (_set(components=[-1]), 'component -1 out of range'),
    (_set(components=[0, 'y1']), 'duplicates'),
    (_set(components=[]), 'non-empty list'),
    (_set(components=None), "components must be 'all'"),
    (_set(components={'y1': 1}), "components must be 'all'"),
    (_set(channel='actuator', components=['y1']), "unknown component 'y1'"),
    (_set(channel='actuator', components=[1]), 'component 1 out of range'),
    ('{"command": "set", "agent": 2, "channel": "sensor", "profile": "bias", "value": NaN}',
     'NaN is not allowed'),
    ('{"command": "set", "agent": 2, "channel": "sensor", "profile": "bias", '
     '"value": Infinity}', 'Infinity is not allowed'),
    ('{"command": "set", "agent": 2, "channel": "sensor", "profile": "bias", '
     '"value": -Infinity}', '-Infinity is not allowed'),
    ('{"command": "set", "agent": 2, "channel": "sensor", "profile": "bias", "value": 1e999}',
     'not finite'),
    ('{"command": "set", "agent": 2, "channel": "sensor", "profile": "bias", "value": 1'
     + '0' * 400 + '}', 'out of the float range'),
    (_set(onset=1.0), 'onset 1 s is in the past'),
    (_set(onset='soon'), 'onset must be a number'),
    (_set(duration=0), 'duration must be > 0'),
    (_set(duration=-2.0), 'duration must be > 0'),
    (_set(duration='long'), 'duration must be a number'),
    (_set(colour='red'), "unknown key(s) ['colour']"),
    (_set(slope=0.1), "unknown key(s) ['slope']"),
    (_set(profile='loss_of_effectiveness', value=_DROP, effectiveness=1.5),
     'effectiveness must lie in [0, 1]'),
    (_set(profile='noise', value=_DROP, std=-1.0), 'std must be >= 0'),
    (_set(profile='noise', value=_DROP, std=0.1, seed=1.5), 'seed must be a non-negative'),
    (_set(profile='sinusoid', value=_DROP, amplitude=0.1, relative='yes'),
     'relative must be true or false'),
    (_set(id=7), 'id must be a non-empty string'),
    (_set(id=''), 'id must be a non-empty string'),
    ('{"command": "clear", "agent": 9}', 'agent 9 out of range'),
    ('{"command": "clear", "agent": "everyone"}', "integer follower id 1..4 or 'all'"),
    ('{"command": "clear", "channel": "both"}', 'channel must be one of'),
    ('{"command": "clear", "profile": "bias"}', "unknown key(s) ['profile'] for clear"),
    ('[' * 100000, 'too long'),
    ('[' * 5000 + ']' * 5000, 'JSON nested 5000 deep, at most 16'),
    ('{"a": ' * 17 + '1' + '}' * 17, 'JSON nested 17 deep'),
    ('"' + '\u00e9' * 32768 + '"', 'too long (65538 bytes'),   # 32,770 characters
    ('{"command": "list", "agent": 1}', "unknown key(s) ['agent'] for list"),
]


def test_table_is_large_and_distinct():
    assert len(MALFORMED) >= 20
    assert len({t for t, _ in MALFORMED}) == len(MALFORMED)


@pytest.mark.parametrize('text,reason', MALFORMED, ids=[r for _, r in MALFORMED])
def test_malformed_command_rejected_with_reason(text, reason):
    with pytest.raises(CommandError) as info:
        parse_command(text, PLANT, N, NOW)
    assert reason in str(info.value)


def test_command_error_is_a_value_error():
    assert issubclass(CommandError, ValueError)


def test_bytes_and_non_text():
    cmd = parse_command(b'{"command": "clear"}', PLANT, N, NOW)
    assert cmd == ClearCommand('all', None)
    with pytest.raises(CommandError, match='UTF-8'):
        parse_command(b'\xff\xfe', PLANT, N, NOW)
    with pytest.raises(CommandError, match='JSON text'):
        parse_command(None, PLANT, N, NOW)


def test_set_normalizes_names_and_defaults_onset_to_now():
    cmd = parse_command(_set(id='abc'), PLANT, N, NOW)
    assert isinstance(cmd, SetCommand)
    assert (cmd.agent, cmd.channel, cmd.id) == (2, 'sensor', 'abc')
    assert cmd.spec == {'profile': 'bias', 'components': [0], 'onset': NOW, 'duration': None,
                        'value': 0.5}
    d = cmd.to_dict()
    assert d['command'] == 'set' and d['agent'] == 2 and d['id'] == 'abc'
    assert json.loads(json.dumps(d)) == d
    assert 'agent 2 sensor' in cmd.summary()


@pytest.mark.parametrize('comps,expect', [
    ('all', [0, 1, 2, 3]), ('y2', [2]), (3, [3]), ([0, 'y2_dot'], [0, 3]), (_DROP, [0, 1, 2, 3])])
def test_component_forms(comps, expect):
    kw = {'components': comps}
    if comps is not _DROP and comps != 'all' and isinstance(comps, list):
        kw['value'] = [0.1] * len(comps)
    cmd = parse_command(_set(**kw), PLANT, N, NOW)
    assert cmd.spec['components'] == expect


def test_actuator_by_input_name_and_vector_params():
    text = json.dumps({'command': 'set', 'agent': 4, 'channel': 'actuator', 'profile': 'sinusoid',
                       'amplitude': [0.3], 'frequency': 2, 'relative': True,
                       'components': PLANT.input_names[0]})
    cmd = parse_command(text, PLANT, N, NOW)
    assert cmd.spec['components'] == [0]
    assert cmd.spec['amplitude'] == [0.3] and cmd.spec['frequency'] == 2.0
    assert cmd.spec['relative'] is True


def test_onset_now_and_future_accepted_past_rejected():
    assert parse_command(_set(onset=NOW), PLANT, N, NOW).spec['onset'] == NOW
    assert parse_command(_set(onset=NOW - 1e-12), PLANT, N, NOW).spec['onset'] == NOW - 1e-12
    assert parse_command(_set(onset=12.0, duration=3), PLANT, N, NOW).spec['duration'] == 3.0
    with pytest.raises(CommandError, match='in the past'):
        parse_command(_set(onset=NOW - 1e-6), PLANT, N, NOW)
    with pytest.raises(CommandError, match='onset must be >= 0'):
        parse_command(_set(onset=-1.0), PLANT, N, -5.0)


def test_onset_in_is_relative_to_the_injectors_now():
    assert parse_command(_set(onset_in=5), PLANT, N, NOW).spec['onset'] == NOW + 5.0
    assert parse_command(_set(onset_in=0.0), PLANT, N, NOW).spec['onset'] == NOW
    for bad in (-1.0, True, 'soon', None):
        with pytest.raises(CommandError, match='onset_in must be a number of seconds >= 0'):
            parse_command(_set(onset_in=bad), PLANT, N, NOW)
    with pytest.raises(CommandError, match='not both'):
        parse_command(_set(onset=NOW + 1, onset_in=1), PLANT, N, NOW)


def test_clear_forms():
    assert parse_command('{"command": "clear"}', PLANT, N, NOW) == ClearCommand('all', None)
    c = parse_command('{"command": "clear", "agent": 3, "channel": "actuator", "id": "x"}',
                      PLANT, N, NOW)
    assert c == ClearCommand(3, 'actuator', 'x')
    assert c.to_dict() == {'command': 'clear', 'agent': 3, 'channel': 'actuator', 'id': 'x'}
    c = parse_command('{"command": "clear", "agent": "all", "channel": "all"}', PLANT, N, NOW)
    assert c == ClearCommand('all', None)


def test_command_id_never_raises():
    assert command_id('{"command": "x", "id": "q1"}') == 'q1'
    assert command_id('nonsense') is None
    assert command_id('[1]') is None
    assert command_id('{"id": 3}') is None


def test_nesting_depth_ignores_brackets_in_strings():
    from resilient_mas_ros.core.fault_commands import nesting_depth

    assert nesting_depth('{"a": [1, {"b": 2}]}') == 3
    assert nesting_depth('{"a": "[[[[[[[[[[[[[[[[[[[[[[[[\\"[["}') == 1
    assert nesting_depth('17') == 0
    with pytest.raises(CommandError, match='nested 17 deep'):
        parse_command('[' * 17 + ']' * 17, PLANT, N, NOW)


def test_signed_commands_with_a_verifier():
    from resilient_mas_ros.core.fault_auth import CommandVerifier, sign

    key = b'k' * 32
    clock = [1000.0]
    ver = CommandVerifier(key, window=30.0, clock=lambda: clock[0])
    cmd = json.loads(_set())
    ok = json.dumps(sign(cmd, key, ts=1000.0))
    assert parse_command(ok, PLANT, N, NOW, ver).spec['value'] == 0.5
    cases = [
        (json.dumps(cmd), 'unsigned'),
        (json.dumps(sign(cmd, b'x' * 32, ts=1000.0)), 'bad signature'),
        (json.dumps(dict(sign(cmd, key, ts=1000.0), value=0.6)), 'bad signature'),
        (json.dumps(sign(cmd, key, ts=960.0)), 'stale timestamp'),
        (ok, 'replayed nonce'),
    ]
    for text, reason in cases:
        with pytest.raises(CommandError, match=reason):
            parse_command(text, PLANT, N, NOW, ver)
    # without a verifier an auth block is ignored
    assert parse_command(ok, PLANT, N, NOW).spec['value'] == 0.5


def test_live_fault_values_are_bounded_by_the_scenarios_limit(tmp_path):
    """
    ``limits.fault_value`` of the scenario bounds live commands as it bounds the file's faults.

    Without it the default bound (1e6) applies: ``set bias 1e300`` is refused.
    """
    import yaml

    from resilient_mas_ros.core.fault_profiles import FAULT_VALUE_LIMIT
    with pytest.raises(CommandError, match='at most 1e\\+06 in magnitude'):
        parse_command(_set(value=1e300), PLANT, N, NOW)
    raw = yaml.safe_load((ROOT / 'config' / 'paper_theorem4.yaml').read_text())
    assert load_scenario(ROOT / 'config' / 'paper_theorem4.yaml').fault_value_limit == \
        FAULT_VALUE_LIMIT
    raw['limits'] = {'fault_value': 10.0}
    path = tmp_path / 'tight.yaml'
    path.write_text(yaml.safe_dump(raw))
    sc = load_scenario(path)
    assert sc.fault_value_limit == 10.0
    ok = parse_command(_set(value=9.5), sc.plant, sc.num_followers, NOW,
                       value_limit=sc.fault_value_limit)
    assert ok.spec['value'] == 9.5
    with pytest.raises(CommandError, match='value must be at most 10 in magnitude, got 50'):
        parse_command(_set(value=50.0), sc.plant, sc.num_followers, NOW,
                      value_limit=sc.fault_value_limit)
