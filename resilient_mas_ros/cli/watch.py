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
``resilient-mas watch``: a terminal dashboard of a running team (rich; works over SSH).

    resilient-mas watch --run-dir out/run          # the domain of a run_scenario.sh run
    resilient-mas watch --domain 7 [--for 60]

Per follower: its status (ok, warn or error from its ``/diagnostics`` statuses -- an intruder,
rejected messages, a large fault estimate --, stale when its ground truth stopped coming, or
outage when its node left the ROS graph: its process is down), its tracking error
``|x_i - x_0|`` and the faults in force; the monitor's index; the run's progress (step of
steps, from the start signal and the leader's stamps) as a bar, with an ETA. On a terminal
the table is redrawn in place; otherwise a plain snapshot is printed every ``--interval`` s.
It ends with the run (the leader's last step), after ``--for`` s, or on Ctrl-C. It only
reads: a watcher never changes a run (nor makes its domain look busy).
"""
import json
import os
import sys
import time

from .. import topics
from ..core.errors import ResilientMasError
from ..core.metrics import tracking_error

STALE_S = 2.0
LEVELS = {0: 'ok', 1: 'warn', 2: 'error', 3: 'stale'}


class TeamView:
    """What the dashboard shows, fed message by message (no ROS here)."""

    def __init__(self, clock=time.monotonic):
        self.clock = clock
        self.start = None          # the start signal (dict)
        self.x0 = None
        self.step = None           # the leader's latest step
        self.first = None          # (clock s, step) of the first step seen: the pace
        self.index = None
        self.errors = {}           # agent -> (|x_i - x_0|, clock s of the sample)
        self.statuses = {}         # agent -> {status name: (level, message)}
        self.faults = {}           # agent -> text
        self.on_the_graph = None   # ids of the followers whose node is on the graph (polled)
        self.were_up = set()       # ... and of those seen there at least once

    def on_start(self, text):
        try:
            d = json.loads(text)
            if int(d['dt_ns']) > 0 and int(d['steps']) > 0 and 'start_ns' in d:
                self.start = d
        except (ValueError, KeyError, TypeError):
            pass

    def on_leader(self, stamp_ns, x0):
        self.x0 = list(x0)
        if self.start is not None:
            self.step = max(0, round((stamp_ns - int(self.start['start_ns']))
                                     / int(self.start['dt_ns'])))
            if self.first is None:
                self.first = (self.clock(), self.step)

    def on_ground_truth(self, agent, x):
        if self.x0 is not None and len(x) == len(self.x0):
            self.errors[agent] = (tracking_error(x, self.x0), self.clock())

    def on_index(self, value):
        self.index = value

    def on_status(self, name, level, message):
        """One ``/diagnostics`` status (``'/follower_2/follower: intruders'``, level 0..3)."""
        node, _, check = name.partition(': ')
        split = topics.split_follower_topic(node)     # '/follower_2/follower' -> (2, 'follower')
        if split is not None and split[1] == topics.FOLLOWER_NODE:
            self.statuses.setdefault(split[0], {})[check] = (int(level), message)

    def on_graph(self, agents):
        """Take the ids of the followers whose node is on the ROS graph now."""
        self.on_the_graph = set(agents)
        self.were_up |= self.on_the_graph

    def on_faults(self, agent, text):
        try:
            d = json.loads(text)
            items = [f'{ch} {f.get("profile", "?")}' for ch, fs in d['faults'].items()
                     for f in fs]
        except (ValueError, KeyError, TypeError, AttributeError):
            return
        self.faults[agent] = ', '.join(items) or 'none'

    @property
    def steps(self):
        return int(self.start['steps']) if self.start else None

    def done(self):
        return self.step is not None and self.steps is not None and self.step >= self.steps

    def eta(self):
        """Seconds to the run's end at the pace seen so far, or None."""
        if self.first is None or self.step is None:
            return None
        t0, k0 = self.first
        dt = self.clock() - t0
        if self.step <= k0 or dt <= 0:
            return None
        return max(0.0, (self.steps - self.step) * dt / (self.step - k0))

    def agents(self):
        n = int(self.start.get('num_followers', 0)) if self.start else 0
        return sorted(set(range(1, n + 1)) | set(self.errors) | set(self.statuses))

    def row(self, agent):
        """``(status, reason, tracking error text, faults)`` of one follower."""
        err = self.errors.get(agent)
        now = self.clock()
        worst = max(self.statuses.get(agent, {}).items(), key=lambda kv: kv[1][0],
                    default=(None, (0, '')))
        level, reason = worst[1][0], (f'{worst[0]}: {worst[1][1]}' if worst[1][0] else '')
        if err is not None and now - err[1] > STALE_S and not self.done():
            level, reason = 3, f'no ground truth for {now - err[1]:.0f} s'
        status = LEVELS.get(level, 'error')
        if worst[0] == 'intruders' and worst[1][0] >= 2:
            status = 'intruder'
        if agent in self.were_up and self.on_the_graph is not None and \
                agent not in self.on_the_graph and not self.done():
            status, reason = 'outage', 'its node left the ROS graph (its process is down)'
        return (status, reason, '-' if err is None else f'{err[0]:.4f}',
                self.faults.get(agent, '-'))

    def progress(self):
        if self.start is None:
            return 'waiting for the start signal'
        if self.step is None:
            return f'started: {self.steps} steps of {int(self.start["dt_ns"]) / 1e6:g} ms'
        eta = self.eta()
        pct = 100.0 * min(self.step, self.steps) / self.steps
        return (f'step {min(self.step, self.steps)} of {self.steps} ({pct:.0f} %)'
                + (f', ETA {eta:.0f} s' if eta is not None and not self.done() else '')
                + ('; run finished' if self.done() else ''))

    def render(self):
        """Return a rich renderable of the whole view."""
        from rich.console import Group
        from rich.table import Table
        table = Table(title=self.start.get('protocol', '') if self.start else '',
                      expand=False)
        for col in ('follower', 'status', 'tracking error', 'faults in force', 'why'):
            table.add_column(col)
        style = {'ok': 'green', 'warn': 'yellow', 'stale': 'magenta', 'outage': 'magenta'}
        for agent in self.agents():
            status, reason, err, faults = self.row(agent)
            table.add_row(f'follower {agent}', f'[{style.get(status, "red")}]{status}[/]', err,
                          faults, reason)
        index = '-' if self.index is None else f'{self.index:.4f}'
        lines = Table.grid()                  # one row each (a bare bar ends no line)
        for bar in self.progress_bar():
            lines.add_row(bar)
        lines.add_row(f'index {index}   {self.progress()}')
        return Group(table, lines)

    def progress_bar(self):
        """Return ``[rich ProgressBar]`` of the steps done once the run has started, else []."""
        from rich.progress_bar import ProgressBar
        if self.start is None or self.step is None:
            return []
        return [ProgressBar(total=self.steps, completed=min(self.step, self.steps), width=40)]


def register(sub):
    """Add the ``watch`` subcommand."""
    p = sub.add_parser('watch', help='terminal dashboard of a running team: per follower '
                       'status, tracking error and faults; the index; progress with ETA')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--run-dir', metavar='DIR',
                       help="a run_scenario.sh run's directory (its run.json names the domain)")
    where.add_argument('--domain', type=int, help="ROS_DOMAIN_ID (default: the environment's)")
    p.add_argument('--for', dest='seconds', type=float, metavar='S',
                   help='stop after S seconds (default: when the run ends)')
    p.add_argument('--interval', type=float, default=5.0, metavar='S',
                   help='seconds between snapshots when the output is not a terminal')
    p.set_defaults(func=cmd_watch)


def cmd_watch(args):
    """Watch until the run ends, ``--for`` elapsed, or Ctrl-C."""
    if args.run_dir:
        from ..run_dir import read_run_file
        try:
            domain, discovery, _, _ = read_run_file(args.run_dir)
        except ValueError as exc:
            raise ResilientMasError(str(exc)) from None
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        if discovery:
            os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = discovery
    elif args.domain is not None:
        if not 0 <= args.domain <= 232:
            raise ResilientMasError(f'--domain must be 0..232, got {args.domain}')
        os.environ['ROS_DOMAIN_ID'] = str(args.domain)
    for name in ('seconds', 'interval'):
        v = getattr(args, name)
        if v is not None and not v > 0:
            raise ResilientMasError(f'--{"for" if name == "seconds" else name} must be > 0, '
                                    f'got {v}')
    return _watch(TeamView(), args.seconds, args.interval)


def _watch(view, seconds, interval):
    import rclpy
    from rclpy.context import Context
    from rich.console import Console
    from rich.live import Live

    from ..fastdds_profile import use_team_profile
    use_team_profile()
    ctx = Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node(f'resilient_mas_watch_{os.getpid()}', context=ctx)
    try:
        feed = _Feed(node, view)
        from rclpy.executors import SingleThreadedExecutor
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        end = None if seconds is None else time.monotonic() + seconds
        console = Console()

        def running():
            return not view.done() and (end is None or time.monotonic() < end)

        def spin_until(t):
            while time.monotonic() < t and running():
                feed.poll()
                ex.spin_once(timeout_sec=0.1)
        print(f'watching ROS domain {os.environ.get("ROS_DOMAIN_ID", "0")} (Ctrl-C ends)',
              file=sys.stderr, flush=True)
        if console.is_terminal:
            with Live(view.render(), console=console, refresh_per_second=4) as live:
                while running():
                    spin_until(time.monotonic() + 0.25)
                    live.update(view.render())
        else:
            while running():
                spin_until(time.monotonic() + interval)
                console.print(view.render())
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


class _Feed:
    """The watcher's subscriptions (followers as their topics appear), feeding a TeamView."""

    def __init__(self, node, view):
        from diagnostic_msgs.msg import DiagnosticArray
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String

        from ..nodes import qos
        self.node, self.view, self.topics = node, view, topics
        self.JointState, self.String, self.qos = JointState, String, qos
        self.seen = set()
        node.create_subscription(String, topics.START, lambda m: view.on_start(m.data),
                                 qos.LATCHED_QOS)
        node.create_subscription(JointState, topics.LEADER_STATE, lambda m: view.on_leader(
            m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m.position), 10)
        node.create_subscription(JointState, topics.MONITOR_INDEX, lambda m: view.on_index(
            m.position[0]) if len(m.position) else None, 10)
        node.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, self._diagnostics,
                                 qos.DIAGNOSTICS_QOS)
        self.last_poll = 0.0

    def _diagnostics(self, msg):
        for st in msg.status:
            self.view.on_status(st.name, int.from_bytes(st.level, 'little')
                                if isinstance(st.level, bytes) else int(st.level), st.message)

    def poll(self):
        """Subscribe to the followers' ground truth and fault sets as they appear (1 Hz)."""
        now = time.monotonic()
        if now - self.last_poll < 1.0:
            return
        self.last_poll = now
        t = self.topics
        self.view.on_graph(
            split[0] for split in (t.split_follower_topic(f'{ns.rstrip("/")}/{name}')
                                   for name, ns in self.node.get_node_names_and_namespaces())
            if split is not None and split[1] == t.FOLLOWER_NODE)
        for topic, _ in self.node.get_topic_names_and_types():
            split = t.split_follower_topic(topic)
            if split is None or topic in self.seen:
                continue
            agent, relative = split
            if relative == t.EVAL_GROUND_TRUTH:
                self.node.create_subscription(self.JointState, topic, lambda m, a=agent:
                                              self.view.on_ground_truth(a, m.position), 10)
            elif relative == t.FAULTS:
                self.node.create_subscription(self.String, topic, lambda m, a=agent:
                                              self.view.on_faults(a, m.data),
                                              self.qos.LATCHED_QOS)
            else:
                continue
            self.seen.add(topic)
