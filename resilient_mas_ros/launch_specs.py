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
from .run_options import RUN_OPTIONS

PACKAGE = 'resilient_mas_ros'
# clients the leader can be told to wait for (start barrier): name -> their ready topic
CLIENTS = {'monitor': topics.MONITOR_READY, 'recorder': topics.RECORDER_READY}
ROLES = ('team', 'leader', 'follower', 'fault_injector', 'monitor', 'recorder', 'live_view')
# executable -> module of its main() (the console scripts of setup.py)
MODULES = {'leader': 'resilient_mas_ros.nodes.leader',
           'follower': 'resilient_mas_ros.nodes.follower',
           'followers': 'resilient_mas_ros.nodes.followers',
           'fault_injector': 'resilient_mas_ros.nodes.fault_injector',
           'monitor': 'resilient_mas_ros.nodes.monitor',
           'recorder': 'resilient_mas_ros.nodes.recorder',
           'live_view': 'resilient_mas_ros.nodes.live_view'}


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
    """
    Return the parameters every run node (leader, followers, monitor) takes, from ``args``.

    Launch arguments are strings, the orchestrator's values typed: both are converted here.
    """
    p = {'scenario': scenario_file, 'mode': str(args.get('mode') or 'lockstep')}
    if p['mode'] not in ('lockstep', 'realtime'):
        raise ValueError(f"mode must be lockstep or realtime, got {p['mode']!r}")
    if args.get('protocol'):
        p['protocol'] = str(args['protocol'])
    if _truthy(args.get('strict', False)):
        p['strict'] = True
    for o in RUN_OPTIONS:   # the one table of run options: each given one, typed
        value = args.get(o.name)
        if o.name not in ('mode', 'protocol') and value not in (None, ''):
            p[o.param] = o.kind(value)
    return p


def _path(value):
    """Return a file argument as an absolute path string ('' when not given)."""
    return str(Path(value).resolve()) if value not in (None, '') else ''


def specs(role, args):
    """
    Process specs of ``role`` (one of :data:`ROLES`) for the run arguments ``args``.

    The one composer of a team: the team launch, ``run_scenario.sh`` (cli/orchestrate.py) and
    the tests start these specs. ``args`` (launch arguments as strings, or typed values):
    scenario (path or bare name), mode, protocol, duration, seed, rate, telemetry_rate,
    sched_priority and cpu_dma_latency (the run nodes); team and recorder also record /
    output; team followers_per_process (K > 1: the followers K to a process, executable
    ``followers`` with ``--ids``) and ``alone`` (ids of followers that keep a process of their
    own whatever K: those an outage kills); follower agent_id; leader wait_for (e.g.
    'monitor,recorder': the clients on other hosts whose start-barrier announcement it waits
    for); fault_key (the run's key file: every process), run_id (the run's id: the injector
    takes, and the live view signs, commands bound to it; the followers take fault sets bound
    to it) and strict (true: stop on an
    intruder); design_file (the run's gains: followers and
    recorder); summary_file (monitor), command_journal (injector), run_command and
    planned_outages (recorder), plant_state_files (``{agent id: file}``: where an outage's
    follower keeps its plant state).

    Returns a list of dicts with ``name`` (the process's name in a run: its log file),
    ``executable``, ``namespace`` ('' = root), ``parameters`` and ``arguments`` (command-line
    arguments before ``--ros-args``), in start order (the leader last).
    """
    if role not in ROLES:
        raise ValueError(f'unknown role {role!r} (one of {", ".join(ROLES)})')
    sc_file = str(Path(resolve_scenario(args.get('scenario') or 'paper_theorem4')).resolve())
    sc = load_scenario(sc_file)
    run = run_parameters(sc_file, args)
    design = _path(args.get('design_file'))
    plant_files = {int(i): str(f) for i, f in (args.get('plant_state_files') or {}).items()}
    out = []

    def add(name, exe, params, ns='', arguments=()):
        out.append({'name': name, 'executable': exe, 'namespace': ns, 'parameters': params,
                    'arguments': list(arguments)})

    def follower(i):
        params = dict(run, agent_id=i)
        if i in plant_files:
            params['plant_state_file'] = plant_files[i]
        add(f'follower_{i}', 'follower', params, topics.follower_ns(i))

    if role in ('team', 'fault_injector'):
        params = {'scenario': sc_file}
        if args.get('command_journal'):
            params['command_journal'] = str(args['command_journal'])
        add('fault_injector', 'fault_injector', params)
    if role == 'recorder' or role == 'team' and _truthy(args.get('record', False)):
        protocol = run.get('protocol', sc.protocol)
        output = args.get('output') or f'{sc.name}_{protocol}_{run["mode"]}.mcap'
        params = {'output': str(Path(output).resolve()), 'scenario': sc_file,
                  'protocol': protocol, 'seed': int(run.get('seed', sc.seed))}
        for key in ('run_command', 'planned_outages'):
            if args.get(key):
                params[key] = str(args[key])
        add('recorder', 'recorder', params)
    live = int(args.get('live') or 0)
    if role == 'live_view' or role == 'team' and live:
        params = {'port': live or 8765, 'host': str(args.get('live_host') or '127.0.0.1')}
        # a team without a key has an open fault channel: so has its live view
        if _truthy(args.get('open_channel', False)) or role == 'team' and not \
                _path(args.get('fault_key')):
            params['open_channel'] = True
        add('live_view', 'live_view', params)
    if role in ('team', 'monitor'):
        params = dict(run)
        if args.get('summary_file'):
            params['summary_file'] = str(args['summary_file'])
        add('monitor', 'monitor', params)
    if role == 'team':
        per_process = _count(args.get('followers_per_process'), 'followers_per_process')
        alone = {int(i) for i in args.get('alone') or ()}
        shared = [i for i in sc.graph.agent_ids if per_process > 1 and i not in alone]
        for i in sc.graph.agent_ids:
            if i not in shared:
                follower(i)
        # the nodes set their own namespaces and agent ids (nodes/followers.py)
        for ids in follower_groups(shared, per_process):
            add(f'followers_{ids}', 'followers', dict(run), arguments=['--ids', ids])
    elif role == 'follower':
        i = int(args.get('agent_id') or 0)
        if i not in sc.graph.agent_ids:
            raise ValueError(f'agent_id must be one of {list(sc.graph.agent_ids)} for '
                             f'scenario {sc.name}, got {args.get("agent_id")!r}')
        follower(i)
    if role == 'team':
        recording = any(x['executable'] == 'recorder' for x in out)
        clients = [topics.MONITOR_READY] + ([topics.RECORDER_READY] if recording else [])
        add('leader', 'leader',
            dict(run, lockstep_clients=[topics.MONITOR_PROGRESS], clients=clients))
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
        add('leader', 'leader', params)
    _channel(out, args, design)
    return out


def with_design_file(args):
    """
    Return ``args`` with the run's ``design_file``: the one given, else designed once and saved.

    What the team launch does before :func:`specs` (``run_scenario.sh`` designs into its run
    directory), so that the followers and the recorder all load one design instead of each
    designing again: saved beside the recording (``<output>.design.json``) when the team
    records, else in a new temporary folder.
    """
    if args.get('design_file'):
        return dict(args)
    import tempfile

    from .core.design_files import design_for, save_design

    sc_file = resolve_scenario(args.get('scenario') or 'paper_theorem4')
    run = run_parameters(str(sc_file), args)
    sc = load_scenario(sc_file).with_overrides(protocol=run.get('protocol'),
                                               seed=run.get('seed'),
                                               duration=run.get('duration'))
    if _truthy(args.get('record', False)) and args.get('output'):
        path = Path(str(args['output'])).resolve().with_suffix('.design.json')
    else:
        path = Path(tempfile.mkdtemp(prefix='rmas_design_')) / 'design.json'
    path.parent.mkdir(parents=True, exist_ok=True)
    save_design(design_for(sc), path)
    return dict(args, design_file=str(path))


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


def _channel(out, args, design):
    """
    Add the fault channel's and the design's parameters to the specs ``out``.

    ``fault_key`` (every process: the injector's signed commands and fault sets, the MACs of
    the team's messages, the live view signing for its clients), ``strict`` (every node with an
    intruder check: the run nodes have it from :func:`run_parameters`) and the run's design
    file (followers and recorder).
    """
    key = _path(args.get('fault_key'))
    strict = _truthy(args.get('strict', False))
    run_id = str(args.get('run_id') or '')
    for x in out:
        if key:   # every process signs or checks with the run's key
            x['parameters']['fault_key'] = key
            if run_id and x['executable'] in ('fault_injector', 'live_view', 'follower',
                                              'followers'):
                x['parameters']['run_id'] = run_id   # its signed commands / fault sets
        if strict and x['executable'] == 'fault_injector':
            x['parameters']['strict'] = True
        if design and x['executable'] in ('follower', 'followers', 'recorder'):
            x['parameters']['design_file'] = design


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


def _quoted(text):
    """``text`` as a YAML single-quoted scalar (ROS reads every ``-p name:=value`` as YAML)."""
    return "'" + str(text).replace("'", "''") + "'"


def spec_argv(spec, python=None):
    """
    Return the command line that starts ``spec`` without launch.

    ``python -m module [arguments] --ros-args [-r __ns:=NS] -p name:=value ...``; strings are
    quoted, so that a value such as ``2,3``, ``true`` or one with ``: `` stays the string given.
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
        elif isinstance(v, int):
            v = str(v)
        elif isinstance(v, (list, tuple)):
            v = '[' + ', '.join(_quoted(x) for x in v) + ']'
        else:
            v = _quoted(v)
        argv += ['-p', f'{k}:={v}']
    return argv


def enclave_args(spec, env):
    """
    Return ``['--enclave', '/resilient_mas/ROLE']`` for ``spec`` under SROS2, else ``[]``.

    As the per-agent scripts do (scripts/_agent.sh): with ``ROS_SECURITY_ENABLE=true`` and no
    ``ROS_SECURITY_ENCLAVE_OVERRIDE``, each process has its enclave, named after its namespace
    (``follower_2``) or its executable (``leader``, ``followers``).
    """
    if env.get('ROS_SECURITY_ENABLE') != 'true' or env.get('ROS_SECURITY_ENCLAVE_OVERRIDE'):
        return []
    return ['--enclave', f'/resilient_mas/{spec["namespace"].lstrip("/") or spec["executable"]}']
