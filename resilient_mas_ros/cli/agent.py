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
The per-agent scripts' one front end: their options, their ``--help``, then the node.

``scripts/_agent.sh`` (sourced by leader.sh, follower.sh, followers.sh, monitor.sh,
fault_injector.sh, recorder.sh) sets up the environment and hands its command line here:

    python3 -m resilient_mas_ros.cli.agent run SCRIPT MODULE NAMESPACE SCENARIO NPRE PRE... ARGS
    python3 -m resilient_mas_ros.cli.agent help SCRIPT

The run options come from the one table (:data:`resilient_mas_ros.run_options.RUN_OPTIONS`),
the host's own (domain, network, keystore) set the environment, the rest become node
parameters. The node's module then runs in this process (no second interpreter start-up), as
``python3 -m MODULE PRE... --ros-args ...`` would. A bad value is one line naming the option,
exit 2, before any node starts.
"""
import argparse
import os
from pathlib import Path
import re
import runpy
import sys

from ..run_options import add_run_options, arg_type, count, RUN_OPTIONS


class _OneLine(argparse.ArgumentParser):
    """Errors as one line ``SCRIPT: --rate must be a positive number, got 'abc'``, exit 2."""

    def error(self, message):
        message = re.sub(r'^argument ([^:]+): ', r'\1 ', message)
        self.exit(2, f'{self.prog}: {message}\n')


def build_parser(prog='agent'):
    """Return the parser of the options every per-agent script has (the docs' tests read it)."""
    ap = _OneLine(prog=prog, add_help=False, allow_abbrev=False,
                  formatter_class=argparse.RawDescriptionHelpFormatter)
    host = ap.add_argument_group('this host')
    host.add_argument('--domain', metavar='ID', type=arg_type(_domain),
                      help='ROS_DOMAIN_ID, 0-232 (default: $ROS_DOMAIN_ID or 0)')
    host.add_argument('--run-dir', metavar='DIR',
                      help='a run of run_scenario.sh (its --out): its ROS domain, discovery range '
                      'and fault key (DIR/run.json; --domain and --fault-key still win), and its '
                      'id for the fault injector, the followers and the live view (signed '
                      'commands and fault sets are bound to the run)')
    host.add_argument('--network', action='store_true',
                      help='discover peers on the network (default: loopback only), with the '
                      'Fast DDS profile config/fastdds_network.xml (UDPv4, 50 ms heartbeat: '
                      'lossy links work) unless FASTDDS_DEFAULT_PROFILES_FILE names a profile of '
                      'your own')
    host.add_argument('--keystore', metavar='DIR',
                      help='SROS2: ROS_SECURITY_KEYSTORE=DIR, ROS_SECURITY_ENABLE=true, '
                      'ROS_SECURITY_STRATEGY=Enforce (unless set); every ROS_SECURITY_* '
                      'variable set by the caller passes through. With security on, each node '
                      'runs in its own enclave /resilient_mas/<role> (leader, follower_<id>, '
                      'fault_injector, monitor, recorder) unless ROS_SECURITY_ENCLAVE_OVERRIDE '
                      'is set')
    add_run_options(ap.add_argument_group('the run (every host gives the same)'))
    node = ap.add_argument_group('this node')
    node.add_argument('--design-file', metavar='FILE',
                      help="follower, recorder: the run's design (gains JSON, checked on load "
                      'by a follower) instead of designing again (run_scenario.sh hands its '
                      'one design over)')
    node.add_argument('--fault-key', metavar='FILE',
                      help="the run's shared key (mode 0600): signed fault commands and fault "
                      'sets, authenticated team messages (give every agent of the run the same '
                      'file; without it the run is open)')
    node.add_argument('--strict', action='store_true',
                      help='stop with an error when a stranger publishes on a topic read')
    node.add_argument('-p', dest='params', action='append', default=[], metavar='NAME:=VALUE',
                      help='extra node parameter (repeatable)')
    node.add_argument('-h', '--help', action='store_true', help='this text')
    ap.epilog = "-- ARGS: everything after -- goes to the node's --ros-args"
    return ap


def _domain(text):
    v = count(text)
    if v > 232:
        raise ValueError(f'must be a ROS domain 0-232, got {text!r}')
    return v


def script_text(script):
    """Return the per-agent script's leading comment (what it starts), for its ``--help``."""
    lines = []
    for ln in Path(script).read_text().splitlines()[1:]:
        if not ln.startswith('#'):
            break
        lines.append(re.sub(r'^# ?', '', ln).replace('see _agent.sh', 'the common options below'))
    return '\n'.join(lines).strip()


def help_text(script):
    """``SCRIPT --help``: what the script starts, then the common options."""
    ap = build_parser(Path(script).name)
    ap.usage = argparse.SUPPRESS   # the script's comment says how to call it
    return f'{script_text(script)}\n\nCommon options:\n{ap.format_help().strip()}'


def _file(value, what):
    p = Path(value)
    if not p.is_file():
        raise SystemExit(f'{what} {value} not found')
    return str(p.resolve())


def node_argv(script, module, ns, scenario, pre, argv, env):
    """
    Return the node's ``sys.argv`` for a per-agent script's command line; set ``env``'s host part.

    Raises SystemExit(2) with one line for a bad option or value.
    """
    prog = Path(script).name
    own, extra = _split(argv)
    ap = build_parser(prog)
    a, unknown = ap.parse_known_args(own)
    if unknown:
        ap.error(f'unknown option {unknown[0]} (see --help)')
    try:
        return _node_argv(a, module, ns, scenario, pre, extra, env, prog)
    except SystemExit as e:
        if isinstance(e.code, str):
            ap.exit(2, f'{prog}: {e.code}\n')
        raise


def _split(argv):
    """Split ``argv`` into the script's options and the node's own --ros-args after ``--``."""
    if '--' not in argv:
        return list(argv), []
    i = argv.index('--')
    return argv[:i], argv[i + 1:]


def _node_argv(a, module, ns, scenario, pre, extra, env, prog):
    run_id = ''
    if a.run_dir:
        from ..run_dir import read_run_file
        try:
            run = read_run_file(a.run_dir)
        except ValueError as exc:
            raise SystemExit(str(exc)) from None
        env['ROS_DOMAIN_ID'] = str(run.domain)
        if run.discovery_range:
            env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = run.discovery_range
        a.fault_key = a.fault_key or run.fault_key
        if module.rsplit('.', 1)[-1] in ('fault_injector', 'live_view', 'follower', 'followers'):
            run_id = run.run_id
    if a.domain is not None:
        env['ROS_DOMAIN_ID'] = str(a.domain)
    dom = env.get('ROS_DOMAIN_ID') or '0'
    if not dom.isdigit() or int(dom) > 232:
        raise SystemExit(f'ROS_DOMAIN_ID must be an integer 0..232, got {dom!r}')
    env['ROS_DOMAIN_ID'] = dom
    if a.network:
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
        from ..fastdds_profile import use_network_profile
        try:
            use_network_profile(env)
        except FileNotFoundError as exc:
            raise SystemExit(f'--network: {exc}') from None
    if a.keystore is not None:
        if not Path(a.keystore).is_dir():
            raise SystemExit(f'keystore {a.keystore} is not a directory')
        env.update(ROS_SECURITY_KEYSTORE=str(Path(a.keystore).resolve()),
                   ROS_SECURITY_ENABLE='true')
        env.setdefault('ROS_SECURITY_STRATEGY', 'Enforce')
    if not scenario:
        raise SystemExit('missing SCENARIO (a YAML file or a name in config/)')
    if scenario.endswith(('.yaml', '.yml')) and not Path(scenario).is_file():
        raise SystemExit(f'scenario file {scenario} not found')
    ros = ['--ros-args'] + (['-r', f'__ns:={ns}'] if ns else [])
    from ..launch_specs import enclave_args
    ros += enclave_args({'namespace': ns, 'executable': module.rsplit('.', 1)[-1]}, env)
    if scenario != '-':   # "-": the node takes no scenario (the recorder)
        sc = Path(scenario)
        ros += ['-p', f'scenario:={sc.resolve() if sc.is_file() else scenario}']
    params = [f'{o}:={v}' for o, v in _run_values(a)]
    if a.design_file:
        params.append(f'design_file:={_file(a.design_file, "--design-file")}')
    if a.fault_key:
        params.append(f'fault_key:={_file(a.fault_key, "fault key file")}')
        if run_id:
            params.append(f'run_id:={run_id}')
    if a.strict:
        params.append('strict:=true')
    for p in params + a.params:
        ros += ['-p', p]
    return [module, *pre, *ros, *extra]


def _run_values(a):
    """(node parameter, value) of each run option given, floats written as floats."""
    for o in RUN_OPTIONS:
        v = getattr(a, o.name)
        if v is not None and not (o.name == 'mode' and v == o.default):
            yield o.param, repr(o.kind(v)) if o.kind is float else o.kind(v)


def main(argv=None):
    """``help SCRIPT`` or ``run SCRIPT MODULE NAMESPACE SCENARIO NPRE PRE... ARGS...``."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ['help'] and len(argv) == 2:
        print(help_text(argv[1]))
        return 0
    if argv[:1] != ['run'] or len(argv) < 6 or not argv[5].isdigit():
        print('usage: python3 -m resilient_mas_ros.cli.agent run SCRIPT MODULE NAMESPACE '
              'SCENARIO NPRE PRE... ARGS... | help SCRIPT (scripts/_agent.sh calls this)',
              file=sys.stderr)
        return 2
    script, module, ns, scenario, npre = argv[1:6]
    pre, rest = argv[6:6 + int(npre)], argv[6 + int(npre):]
    if {'-h', '--help'} & set(_split(rest)[0]):
        print(help_text(script))
        return 0
    sys.argv = node_argv(script, module, ns, scenario, pre, rest, os.environ)
    runpy.run_module(module, run_name='__main__', alter_sys=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
