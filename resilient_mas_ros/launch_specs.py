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
What a launch of the team (or of one role) starts: one spec per process, no launch import.

The launch files in ``launch/`` turn each spec into a ``launch_ros.actions.Node``; tests start
the very same specs as plain processes (:func:`spec_argv`) where ``launch`` is not installed.
Run nodes get the scenario as an absolute file path (a bare name is resolved once, here), so
that every process of a run reads the same file.
"""
from pathlib import Path
import sys

from . import topics
from .core.scenario import load_scenario, resolve_scenario

PACKAGE = 'resilient_mas_ros'
# clients the leader can be told to wait for (start barrier): name -> their ready topic
CLIENTS = {'monitor': topics.MONITOR_READY, 'recorder': topics.RECORDER_READY}
ROLES = ('team', 'leader', 'follower', 'fault_injector', 'monitor', 'recorder')
# executable -> module of its main() (the console scripts of setup.py)
MODULES = {'leader': 'resilient_mas_ros.nodes.leader',
           'follower': 'resilient_mas_ros.nodes.follower',
           'followers': 'resilient_mas_ros.nodes.followers',
           'fault_injector': 'resilient_mas_ros.nodes.fault_injector',
           'monitor': 'resilient_mas_ros.nodes.monitor',
           'recorder': 'resilient_mas_ros.nodes.recorder'}


def _truthy(value):
    if isinstance(value, bool):
        return value
    v = str(value).strip().lower()
    if v in ('true', '1', 'yes', 'on'):
        return True
    if v in ('false', '0', 'no', 'off', ''):
        return False
    raise ValueError(f'not a boolean: {value!r} (true or false)')


def run_parameters(scenario_file, args):
    """Return the parameters every run node takes, from launch arguments (strings or values)."""
    p = {'scenario': scenario_file, 'mode': str(args.get('mode', 'lockstep'))}
    if p['mode'] not in ('lockstep', 'realtime'):
        raise ValueError(f"mode must be lockstep or realtime, got {p['mode']!r}")
    if args.get('protocol'):
        p['protocol'] = str(args['protocol'])
    for key, param, conv in (('duration', 'duration', float), ('seed', 'seed', int),
                             ('rate', 'realtime_rate', float),
                             ('telemetry_rate', 'telemetry_rate', float)):
        value = args.get(key)
        if value not in (None, ''):
            p[param] = conv(value)
    return p


def specs(role, args):
    """
    Process specs of ``role`` (one of :data:`ROLES`) for launch arguments ``args``.

    ``args``: scenario (path or bare name), mode, protocol, duration, seed, rate,
    telemetry_rate; team and recorder also record / output; team followers_per_process (K > 1:
    the followers K to a process, executable ``followers`` with ``--ids``); follower
    agent_id; leader wait_for (e.g. 'monitor,recorder': the clients on other hosts whose
    start-barrier announcement it waits for); fault_key (a
    key file: injector and followers) and strict (true: stop on an intruder). Returns a list
    of dicts with ``executable``, ``namespace`` ('' = root), ``parameters`` and ``arguments``
    (command-line arguments before ``--ros-args``).
    """
    if role not in ROLES:
        raise ValueError(f'unknown role {role!r} (one of {", ".join(ROLES)})')
    sc_file = str(Path(resolve_scenario(args.get('scenario') or 'paper_theorem4')).resolve())
    sc = load_scenario(sc_file)
    run = run_parameters(sc_file, args)
    out = []

    def add(exe, params, ns='', arguments=()):
        out.append({'executable': exe, 'namespace': ns, 'parameters': params,
                    'arguments': list(arguments)})

    if role in ('team', 'fault_injector'):
        add('fault_injector', {'scenario': sc_file})
    if role == 'recorder' or role == 'team' and _truthy(args.get('record', False)):
        protocol = run.get('protocol', sc.protocol)
        output = args.get('output') or f'{sc.name}_{protocol}_{run["mode"]}.mcap'
        add('recorder', {'output': str(Path(output).resolve()), 'scenario': sc_file,
                         'protocol': protocol, 'seed': int(run.get('seed', sc.seed))})
    if role in ('team', 'monitor'):
        add('monitor', dict(run))
    if role == 'team':
        per_process = _count(args.get('followers_per_process'), 'followers_per_process')
        if per_process == 1:
            for i in sc.graph.agent_ids:
                add('follower', dict(run, agent_id=i), topics.follower_ns(i))
        else:   # the nodes set their own namespaces and agent ids (nodes/followers.py)
            for ids in follower_groups(sc.graph.agent_ids, per_process):
                add('followers', dict(run), arguments=['--ids', ids])
    elif role == 'follower':
        i = int(args.get('agent_id') or 0)
        if i not in sc.graph.agent_ids:
            raise ValueError(f'agent_id must be one of {list(sc.graph.agent_ids)} for '
                             f'scenario {sc.name}, got {args.get("agent_id")!r}')
        add('follower', dict(run, agent_id=i), topics.follower_ns(i))
    if role == 'team':
        recording = any(x['executable'] == 'recorder' for x in out)
        clients = [topics.MONITOR_READY] + ([topics.RECORDER_READY] if recording else [])
        add('leader', dict(run, lockstep_clients=[topics.MONITOR_PROGRESS], clients=clients))
    elif role == 'leader':
        wait = [w.strip() for w in str(args.get('wait_for') or '').split(',') if w.strip()]
        bad = [w for w in wait if w not in CLIENTS]
        if bad:
            raise ValueError(f'wait_for: unknown {bad} (a comma-separated list of '
                             f'{", ".join(CLIENTS)})')
        # [''] = none (a ROS string-array parameter cannot be an empty list)
        params = dict(run, clients=[CLIENTS[w] for w in wait] or [''])
        if 'monitor' in wait:
            params['lockstep_clients'] = [topics.MONITOR_PROGRESS]
        add('leader', params)
    _channel(out, args)
    return out


def _count(value, name):
    if value in (None, ''):
        return 1
    try:
        n = int(str(value).strip())
    except ValueError:
        n = 0
    if n < 1:
        raise ValueError(f'{name} must be a whole number >= 1, got {value!r}')
    return n


def _channel(out, args):
    """
    Return the fault channel's launch arguments.

    ``fault_key`` (injector and followers: signed commands and fault sets) and ``strict`` (every
    node with an intruder check).
    """
    key = str(args.get('fault_key') or '')
    strict = _truthy(args.get('strict', False))
    for x in out:
        if key and x['executable'] in ('fault_injector', 'follower', 'followers'):
            x['parameters']['fault_key'] = str(Path(key).resolve())
        if strict and x['executable'] != 'recorder':
            x['parameters']['strict'] = True


def parse_ids(text):
    """``'1-4,7,9-10'`` -> [1, 2, 3, 4, 7, 9, 10] (ValueError with a reason when malformed)."""
    out = []
    for part in str(text).split(','):
        part = part.strip()
        lo, sep, hi = part.partition('-')
        if not lo.isdigit() or (sep and not hi.isdigit()):
            raise ValueError(f'follower ids must look like 1-16 or 1,3,5-7, got {text!r}')
        a, b = int(lo), int(hi) if sep else int(lo)
        if a < 1 or b < a:
            raise ValueError(f'bad follower id range {part!r} in {text!r}')
        out.extend(range(a, b + 1))
    if len(set(out)) != len(out):
        raise ValueError(f'follower ids listed twice in {text!r}')
    return out


def id_ranges(ids):
    """[1, 2, 3, 5, 7, 8] -> '1-3,5,7-8' (the IDS argument of scripts/followers.sh)."""
    out, ids = [], sorted(ids)
    a = 0
    while a < len(ids):
        b = a
        while b + 1 < len(ids) and ids[b + 1] == ids[b] + 1:
            b += 1
        out.append(str(ids[a]) if a == b else f'{ids[a]}-{ids[b]}')
        a = b + 1
    return ','.join(out)


def follower_groups(ids, per_process):
    """
    Split follower ids into processes of at most ``per_process`` nodes, in id order.

    The IDS argument of each (``scripts/followers.sh IDS``), e.g. ``['1-4', '5-8']``.
    """
    if int(per_process) < 1:
        raise ValueError(f'followers_per_process must be >= 1, got {per_process!r}')
    ids, k = sorted(ids), int(per_process)
    return [id_ranges(ids[s:s + k]) for s in range(0, len(ids), k)]


def spec_argv(spec, python=None):
    """
    Return the command line that starts ``spec`` without launch.

    ``python -m module --ros-args``.
    """
    argv = [python or sys.executable, '-m', MODULES[spec['executable']],
            *spec.get('arguments', ()), '--ros-args']
    if spec['namespace']:
        argv += ['-r', f'__ns:={spec["namespace"]}']
    for k, v in spec['parameters'].items():
        if isinstance(v, bool):
            v = 'true' if v else 'false'
        elif isinstance(v, float):
            v = repr(v)
        elif isinstance(v, list):
            v = '[' + ', '.join(f"'{x}'" for x in v) + ']'
        argv += ['-p', f'{k}:={v}']
    return argv
