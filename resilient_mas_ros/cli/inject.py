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

r"""
``resilient-mas inject``: send one fault command to the running fault injector.

::

    resilient-mas inject set --agent 2 --channel sensor --profile bias --value 0.5 \
        --components y1 [--onset T | --in S] [--duration D] [--param key=value ...]
    resilient-mas inject clear [--agent 2|all] [--channel sensor|actuator]
    resilient-mas inject raw '{"command": "clear", "agent": 2}'
    resilient-mas inject list [--json]
    resilient-mas inject keygen FILE

It builds the JSON command (format: :mod:`resilient_mas_ros.core.fault_commands`), waits up to
``--timeout`` s for the injector's subscription to match, publishes the command once, waits up
to ``--timeout`` s more for the injector's event answering it, and prints that event. Exit
status: 0 accepted, 1 rejected, 2 no injector (or no answer) within the timeout.
``--print-only`` prints the JSON and the equivalent ``ros2 topic pub`` line without ROS.
``--fault-key FILE`` (or ``$RESILIENT_MAS_FAULT_KEY``) signs the command for an injector that
has a key (see :mod:`resilient_mas_ros.core.fault_auth`); ``keygen`` writes a new key file
(mode 0600). ``list`` prints the injector's schedule: per agent and channel, the faults in
force and those scheduled for later.

Validation is the injector's (it knows the scenario); this tool only shapes the JSON. To find
its own answer among other clients' events it adds an ``"id"`` to the command (``raw`` too,
when the text is a JSON object without one).
"""
import argparse
import json
import os
import sys
import time
import uuid

from .. import topics
from ..core.fault_profiles import PROFILES
from ..core.faults import CHANNELS

DEFAULT_TIMEOUT = 10.0
EXIT_ACCEPTED, EXIT_REJECTED, EXIT_NO_INJECTOR = 0, 1, 2
_SPIN_STEP = 0.05


def register(subparsers):
    """Add ``inject`` (with verbs ``set``, ``clear``, ``raw``) to the ``resilient-mas`` CLI."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument('--timeout', type=float, default=DEFAULT_TIMEOUT, metavar='S',
                        help='seconds to wait for the injector, and again for its answer '
                        f'(default {DEFAULT_TIMEOUT:g})')
    common.add_argument('--print-only', action='store_true',
                        help='print the JSON and the equivalent ros2 topic pub line; no ROS')
    common.add_argument('--fault-key', metavar='FILE',
                        default=os.environ.get('RESILIENT_MAS_FAULT_KEY') or None,
                        help='sign the command with this shared key file (mode 0600; default '
                        '$RESILIENT_MAS_FAULT_KEY)')
    common.add_argument('--run-dir', metavar='DIR',
                        help='a run of run_scenario.sh (its --out): use its ROS domain, discovery '
                        'range and fault key (DIR/run.json; --fault-key still wins), and bind '
                        'the signed command to that run (its injector takes no other)')

    p = subparsers.add_parser('inject', help='send a live fault command to the fault injector',
                              description=__doc__.split('::')[0].strip(),
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    verbs = p.add_subparsers(dest='verb', metavar='VERB')
    verbs.required = True

    s = verbs.add_parser('set', parents=[common], help='add or replace a fault',
                         description='Add a fault on one agent channel, or replace the fault on '
                         'the same component set. Profiles and their parameters: ' +
                         '; '.join(f'{k} [{", ".join(v.required + tuple(v.optional))}]'
                                   for k, v in PROFILES.items()))
    s.add_argument('--agent', type=int, required=True, help='follower id (1..N)')
    s.add_argument('--channel', choices=CHANNELS, required=True)
    s.add_argument('--profile', choices=sorted(PROFILES), required=True)
    s.add_argument('--value', type=_json_value, metavar='X',
                   help='the value parameter (bias, step): a number or a JSON list')
    s.add_argument('--components', nargs='+', metavar='C',
                   help="component names or 0-based indices (also comma separated), or 'all' "
                   '(default all)')
    when = s.add_mutually_exclusive_group()
    when.add_argument('--onset', type=float, metavar='T', help='scenario time (s); default now')
    when.add_argument('--in', dest='onset_in', type=float, metavar='S',
                      help="S seconds from the injector's now (never late, however loaded)")
    s.add_argument('--duration', type=float, metavar='D', help='seconds; default forever')
    s.add_argument('--param', action='append', default=[], metavar='KEY=VALUE',
                   help='another profile parameter, VALUE as JSON when it parses (numbers, '
                   'lists, true/false), else a string; repeatable')
    s.set_defaults(func=_run, build=_build_set)

    c = verbs.add_parser('clear', parents=[common], help='remove faults')
    c.add_argument('--agent', type=_agent_arg, default='all', help="follower id or 'all' "
                   '(default all)')
    c.add_argument('--channel', choices=CHANNELS + ('all',), default='all',
                   help='default: both channels')
    c.set_defaults(func=_run, build=_build_clear)

    r = verbs.add_parser('raw', parents=[common], help='send a JSON command text as it is')
    r.add_argument('text', help='the JSON command')
    r.set_defaults(func=_run, build=lambda a: a.text)

    lst = verbs.add_parser('list', parents=[common], help="the injector's schedule: faults "
                           'in force and scheduled, per agent')
    lst.add_argument('--json', action='store_true', help='print the schedule as JSON')
    lst.set_defaults(func=_run, build=lambda a: json.dumps({'command': 'list'}))

    k = verbs.add_parser('keygen', help='write a new shared key file (mode 0600)')
    k.add_argument('file', help='the key file to create (never overwritten)')
    k.set_defaults(func=_keygen)


def _keygen(args):
    from ..core.fault_auth import KeyFileError, generate_key_file
    try:
        generate_key_file(args.file)
    except KeyFileError as exc:
        print(f'resilient-mas inject keygen: error: {exc}', file=sys.stderr)
        return 2
    print(f'wrote a new fault key to {args.file} (mode 0600); give it to the injector, the '
          'followers and inject: --fault-key', file=sys.stderr)
    return 0


def _json_value(s):
    try:
        return json.loads(s)
    except ValueError:
        return s


def _agent_arg(s):
    if s == 'all':
        return s
    try:
        return int(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a follower id or 'all', got {s!r}") from None


def _components_arg(tokens):
    out = []
    for tok in tokens:
        for part in (p.strip() for p in tok.split(',')):
            if part:
                out.append(int(part) if part.lstrip('-').isdigit() else part)
    return 'all' if out == ['all'] else out


def _build_set(args):
    cmd = {'command': 'set', 'agent': args.agent, 'channel': args.channel,
           'profile': args.profile}
    if args.value is not None:
        cmd['value'] = args.value
    if args.components is not None:
        cmd['components'] = _components_arg(args.components)
    if args.onset is not None:
        cmd['onset'] = args.onset
    if args.onset_in is not None:
        cmd['onset_in'] = args.onset_in
    if args.duration is not None:
        cmd['duration'] = args.duration
    for kv in args.param:
        key, sep, val = kv.partition('=')
        key = key.strip()
        if not sep or not key:
            raise SystemExit(f'resilient-mas inject: error: --param wants KEY=VALUE, got {kv!r}')
        if key in cmd:
            raise SystemExit(f'resilient-mas inject: error: --param {key} given twice (or also '
                             'as an option)')
        cmd[key] = _json_value(val)
    return json.dumps(cmd)


def _build_clear(args):
    return json.dumps({'command': 'clear', 'agent': args.agent, 'channel': args.channel})


def ros2_pub_line(text):
    r"""
    Return the ``ros2 topic pub --once`` shell line that publishes command ``text`` reliably.

    ``-w 1`` waits for the injector (the command topic's only subscriber); ``--keep-alive 2``
    keeps the publisher up 2 s after publishing, so that the injector, which may discover the
    new publisher a moment after the publisher discovered it, still gets the command (with
    ros2's default 0.1 s, that race loses about one command in fifty).

    The text goes in a YAML single-quoted scalar (``'`` doubled) inside a shell double-quoted
    word (``\``, ``"``, ``$`` and backquote escaped).
    """
    yaml_text = "{data: '" + text.replace("'", "''") + "'}"
    for ch in ('\\', '"', '$', '`'):
        yaml_text = yaml_text.replace(ch, '\\' + ch)
    return (f'ros2 topic pub --once -w 1 --keep-alive 2 {topics.INJECTOR_COMMAND} '
            f'std_msgs/msg/String "{yaml_text}"')


def with_id(text, cid):
    """
    Give a JSON-object command text the id ``cid`` unless it has one.

    Returns ``(text, id)``: the text with ``"id"`` inserted textually right after the opening
    brace (so the rest, mistakes included, reaches the injector unchanged) and the id to match
    the answer by; ``id`` is None for text that is not a JSON object (match by text then).
    """
    try:
        obj = json.loads(text)
    except (ValueError, RecursionError):
        return text, None
    if not isinstance(obj, dict):
        return text, None
    if 'id' in obj:
        return text, obj['id'] if isinstance(obj['id'], str) else None
    body = text.lstrip()[1:]
    sep = '' if body.strip().startswith('}') else ', '
    return '{"id": ' + json.dumps(cid) + sep + body, cid


def _matches(ev, text, cid):
    if not isinstance(ev, dict):
        return False
    if cid is not None:
        return ev.get('id') == cid
    return ev.get('command') == text


def send(text, timeout=DEFAULT_TIMEOUT, key=None, run=None):
    """
    Publish one command and wait for the injector's answer.

    :param text: the JSON command (an id is added, see :func:`with_id`).
    :param timeout: seconds to wait for the injector's subscription, and again for the answer.
    :param key: shared key (bytes) to sign the command with, or None.
    :param run: the id of the run to bind the signed command to (run.json), or None.
    :returns: ``(event dict or None, message)``; None when no injector or no answer in time.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    from ..nodes import qos
    from ..fastdds_profile import use_team_profile

    text, cid = with_id(text, f'cli-{os.getpid()}-{uuid.uuid4().hex[:8]}')
    if key is not None:
        from ..core.fault_auth import sign_text
        text = sign_text(text, key, run=run)
    use_team_profile()
    ctx = Context()
    rclpy.init(context=ctx)
    node = None
    try:
        node = rclpy.create_node(f'resilient_mas_inject_{os.getpid()}', context=ctx)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        answers = []

        def on_event(msg):
            try:
                ev = json.loads(msg.data)
            except ValueError:
                return
            if _matches(ev, text, cid):
                answers.append(ev)

        node.create_subscription(String, topics.INJECTOR_EVENTS, on_event, qos.EVENTS_QOS)
        pub = node.create_publisher(String, topics.INJECTOR_COMMAND, qos.COMMAND_QOS)
        deadline = time.monotonic() + timeout
        while (pub.get_subscription_count() == 0
               or node.count_publishers(topics.INJECTOR_EVENTS) == 0):
            if time.monotonic() > deadline:
                return None, (f'no fault injector found: nothing subscribed to '
                              f'{topics.INJECTOR_COMMAND} within {timeout:g} s (is it running, '
                              f'with the same ROS_DOMAIN_ID '
                              f"{os.environ.get('ROS_DOMAIN_ID', '0')} and discovery range "
                              f"{os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET')}? "
                              'on another host: --network on both sides)')
            executor.spin_once(timeout_sec=_SPIN_STEP)
        pub.publish(String(data=text))
        deadline = time.monotonic() + timeout
        while not answers:
            if time.monotonic() > deadline:
                subs = node.count_subscribers(topics.INJECTOR_COMMAND)
                why = (f'{subs} subscribers on {topics.INJECTOR_COMMAND}: a node other than '
                       'the injector reads the commands' if subs > 1 else
                       'the injector is gone, or busy (an overloaded event on '
                       f'{topics.INJECTOR_EVENTS} counts what it dropped)')
                return None, (f'the fault injector did not answer on {topics.INJECTOR_EVENTS} '
                              f'within {timeout:g} s; likely cause: {why}')
            executor.spin_once(timeout_sec=_SPIN_STEP)
        return answers[0], ''
    finally:
        if node is not None:
            node.destroy_node()
        ctx.try_shutdown()


def _run(args):
    text = args.build(args)
    if args.print_only:
        print(text)
        print(ros2_pub_line(text))
        return EXIT_ACCEPTED
    key = None
    if args.run_dir:
        problem = use_run_dir(args)
        if problem:
            print(f'resilient-mas inject: error: {problem}', file=sys.stderr)
            return EXIT_NO_INJECTOR
    if args.fault_key:
        from ..core.fault_auth import KeyFileError, load_key
        try:
            key = load_key(args.fault_key)
        except KeyFileError as exc:
            print(f'resilient-mas inject: error: {exc}', file=sys.stderr)
            return EXIT_NO_INJECTOR
    ev, message = send(text, args.timeout, key, run=getattr(args, 'run_id', None))
    if ev is None:
        print(f'resilient-mas inject: {message}', file=sys.stderr)
        return EXIT_NO_INJECTOR
    if 'schedule' in ev and not getattr(args, 'json', True):
        print_schedule(ev)
    else:
        print(json.dumps(ev))
    status = ev.get('event')
    print(f"{status}: {ev.get('reason', '')}", file=sys.stderr)
    return EXIT_ACCEPTED if status == 'accepted' else EXIT_REJECTED


def use_run_dir(args):
    """
    Take the ROS domain, discovery range, key and id of the run in ``args.run_dir``.

    Reads its run file (:mod:`..run_dir`); sets the environment this process's ROS context is
    made from, ``args.fault_key`` unless given, and ``args.run_id`` (signed commands are bound
    to the run). Returns a problem or None.
    """
    from ..run_dir import read_run_file
    try:
        domain, discovery, key, args.run_id = read_run_file(args.run_dir)
    except ValueError as exc:
        return str(exc)
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    if discovery:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery
    if not args.fault_key and key:
        args.fault_key = key
    return None


def print_schedule(ev):
    """Print the answer to ``list`` as a table: agent, channel, in force / scheduled, fault."""
    print(f"fault injector schedule at scenario time t = {ev.get('t', 0.0):.3f} s")
    for agent, entry in sorted(ev['schedule'].items(), key=lambda kv: int(kv[0])):
        print(f"follower {agent} (fault set #{entry['seq']}):")
        empty = True
        for when in ('in_force', 'scheduled'):
            for ch, specs in sorted(entry[when].items()):
                for f in specs:
                    empty = False
                    until = '' if f.get('duration') is None else \
                        f" until {f['onset'] + f['duration']:g} s"
                    params = {k: v for k, v in f.items()
                              if k not in ('profile', 'components', 'onset', 'duration')}
                    label = 'in force ' if when == 'in_force' else 'scheduled'
                    print(f"  {label}  {ch:<8} {f['profile']:<22} components "
                          f"{f['components']} from {f['onset']:g} s{until} {params}")
        if empty:
            print('  no faults')
