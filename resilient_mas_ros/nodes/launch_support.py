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
Launch descriptions of the whole team and of each role, for the files in ``launch/``.

Needs ``launch`` and ``launch_ros`` (a sourced ROS 2; they are not on PyPI). What each launch
starts comes from :mod:`resilient_mas_ros.launch_specs`, which does not need them. The team
launch ends when the monitor has scored the last step (every node then gets SIGINT and exits
0), or as soon as a run node exits with an error.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction
from launch.actions import RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from ..launch_specs import PACKAGE, ROLES, specs, with_design_file
from ..run_options import RUN_OPTIONS

#: name -> (default, description): the scenario and the run options marked for launch
RUN_ARGUMENTS = {'scenario': ('paper_theorem4', 'scenario YAML file, or a name in config/'),
                 **{o.name: (o.default if o.kind is str else '', o.description)
                    for o in RUN_OPTIONS if o.launch}}
OUTPUT = ('', 'recording file (default: <scenario>_<protocol>_<mode>.mcap here)')
FAULT_KEY = ('', "the run's key file: signed fault commands and fault sets, authenticated "
             "team messages ('' = an open run)")
STRICT = ('false', 'true: a node stops with an error when a stranger publishes on its topics')
LIVE = ('0', 'port of a live view (Foxglove WebSocket server) of the team; 0 = none')
LIVE_HOST = ('127.0.0.1', 'address the live view binds (127.0.0.1: this machine only)')
ROLE_ARGUMENTS = {
    'team': {**RUN_ARGUMENTS, 'record': ('false', 'also start the MCAP recorder'),
             'output': OUTPUT, 'fault_key': FAULT_KEY, 'strict': STRICT,
             'design_file': ('', "the run's gains JSON (resilient-mas design --out; '' = "
                                 'designed once at launch, saved beside the recording)'),
             'followers_per_process': ('1', 'follower nodes per process (K > 1: the '
                                            'followers executable, K nodes each)'),
             'live': LIVE, 'live_host': LIVE_HOST},
    'leader': {**RUN_ARGUMENTS, 'wait_for': ('', 'clients to wait for before the start, '
                                                 'comma-separated: monitor,recorder'),
               'fault_key': FAULT_KEY, 'strict': STRICT},
    'follower': {**RUN_ARGUMENTS, 'agent_id': ('1', 'which follower, 1..N'),
                 'fault_key': FAULT_KEY, 'strict': STRICT},
    'fault_injector': {'scenario': RUN_ARGUMENTS['scenario'], 'fault_key': FAULT_KEY,
                       'strict': STRICT},
    'monitor': {**RUN_ARGUMENTS, 'fault_key': FAULT_KEY, 'strict': STRICT},
    'recorder': {'scenario': RUN_ARGUMENTS['scenario'], 'output': OUTPUT,
                 'mode': RUN_ARGUMENTS['mode'], 'protocol': RUN_ARGUMENTS['protocol'],
                 'seed': RUN_ARGUMENTS['seed'], 'fault_key': FAULT_KEY},
    'live_view': {'live': ('8765', 'port of the Foxglove WebSocket server'),
                  'live_host': LIVE_HOST, 'fault_key': FAULT_KEY,
                  'open_channel': ('false', 'true: accept unsigned client fault commands')},
}
RUN_NODES = ('leader', 'follower', 'followers', 'monitor')
# launch sends SIGINT to the long-lived helpers when the run is over and escalates to SIGTERM
# after sigterm_timeout (5 s by default); the recorder finalizes its file then, which a loaded
# machine once took longer than 5 s for (the injector too): give them longer before the
# escalation (an ERROR line in launch's log, though they then still exit 0)
HELPER_SIGTERM_TIMEOUT = '20'


def launch_description(role):
    """Return the LaunchDescription of ``role`` ('team' or one node's role)."""
    if role not in ROLES:
        raise ValueError(f'unknown role {role!r} (one of {", ".join(ROLES)})')
    args = ROLE_ARGUMENTS[role]
    decl = [DeclareLaunchArgument(name, default_value=default, description=text)
            for name, (default, text) in args.items()]
    return LaunchDescription(decl + [OpaqueFunction(function=_nodes, args=[role, list(args)])])


def _nodes(context, role, names):
    values = {n: LaunchConfiguration(n).perform(context) for n in names}
    if role == 'team':   # one design for the whole team, handed to the followers and recorder
        values = with_design_file(values)
    actions = []
    for spec in specs(role, values):
        extra = {} if spec['executable'] in RUN_NODES else {
            'sigterm_timeout': HELPER_SIGTERM_TIMEOUT}
        node = Node(package=PACKAGE, executable=spec['executable'],
                    namespace=spec['namespace'] or None, parameters=[spec['parameters']],
                    arguments=spec['arguments'], output='screen', **extra)
        actions.append(node)
        if role == 'team' and spec['executable'] in RUN_NODES:
            actions.append(RegisterEventHandler(OnProcessExit(
                target_action=node, on_exit=_on_run_node_exit(spec))))
    return actions


def _on_run_node_exit(spec):
    who = ' '.join([spec['executable'], spec['namespace'], *spec['arguments']]).replace('  ', ' ')

    def on_exit(event, context):
        if event.returncode != 0:
            return [EmitEvent(event=Shutdown(
                reason=f'{who} exited with status {event.returncode}: the run failed'))]
        if spec['executable'] == 'monitor':
            return [EmitEvent(event=Shutdown(reason='run finished (the monitor scored it)'))]
        return []
    return on_exit
