"""Fault injector node: live JSON fault commands in, per-follower fault sets out.

Subscribes to ``/fault_injector/command`` (std_msgs/String JSON, see
:mod:`resilient_mas_ros.core.fault_commands` for the format), validates every command against
the scenario's plant and team, and publishes the changed follower's fault set on
``/follower_<i>/faults`` (latched, so late-starting followers get the faults in force). At
start it publishes every follower's scheduled faults from the scenario file. Every command is
answered by one event on ``/fault_injector/events``::

    {"event": "accepted" | "rejected", "reason": str, "command": <parsed dict | raw text>,
     "t": <scenario time, s>, "id": <the command's id, when it had one>}

Scenario time comes from the start signal and the leader's state stamps
(:class:`~resilient_mas_ros.core.fault_commands.RunClock`). The node never dies on input: any
failure while handling a command is reported as a rejection.

Run: ``ros2 run resilient_mas_ros fault_injector --ros-args -p scenario:=<file.yaml>``.
"""
import json
from pathlib import Path
import sys

from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from .. import topics
from ..core.errors import ScenarioError
from ..core.fault_commands import CommandError, FaultBook, RunClock, command_id, parse_command
from ..core.scenario import load_scenario
from ..msgs import ns_from_stamp

PACKAGE = 'resilient_mas_ros'
_LOG_TEXT_CHARS = 300     # commands are logged truncated to this many characters


def resolve_scenario_path(path):
    """Return ``path`` if it exists, else the package's installed ``config/<path>`` if that does.

    :param path: scenario file path as given on the command line.
    :returns: a :class:`pathlib.Path` (unchanged when nothing better is found, so the loader
        reports the path the user gave).
    """
    p = Path(path)
    if p.exists() or p.is_absolute():
        return p
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory(PACKAGE)) / 'config' / p
    except Exception:       # no ament index, or the package is not installed: keep the path
        return p
    return share if share.exists() else p


class FaultInjector(Node):
    """Validates fault commands and publishes per-follower fault sets; see the module doc."""

    def __init__(self, **kwargs):
        """Load the scenario, publish the scheduled fault sets, then listen for commands.

        :param kwargs: passed to :class:`rclpy.node.Node` (e.g. ``context``).
        :raises ScenarioError: when the ``scenario`` parameter is empty, not a string or names
            a bad scenario file.
        """
        super().__init__('fault_injector', **kwargs)
        try:
            self.declare_parameter('scenario', '', ParameterDescriptor(
                description='Scenario YAML file (plant, team size, scheduled faults).',
                read_only=True))
        except ParameterException as exc:
            raise ScenarioError('scenario', f'parameter must be a string path ({exc})') from None
        path = self.get_parameter('scenario').value
        if not path:
            raise ScenarioError('scenario', 'parameter is required: pass '
                                '--ros-args -p scenario:=<file.yaml>')
        self.scenario = load_scenario(resolve_scenario_path(path))
        self.book = FaultBook.from_scenario(self.scenario)
        self.clock = RunClock()

        self._fault_pubs = {
            a: self.create_publisher(String, topics.follower_topic(a, topics.FAULTS),
                                     topics.LATCHED_QOS)
            for a in self.book.agents}
        self._events = self.create_publisher(String, topics.INJECTOR_EVENTS, topics.EVENTS_QOS)
        for a in self.book.agents:
            self._publish_fault_set(a)
        self.create_subscription(String, topics.START, self._on_start, topics.LATCHED_QOS)
        self.create_subscription(JointState, topics.LEADER_STATE, self._on_leader,
                                 topics.STATE_QOS)
        # Created last: a client that sees this subscription knows the scheduled sets are out.
        self.create_subscription(String, topics.INJECTOR_COMMAND, self._on_command,
                                 topics.COMMAND_QOS)
        n_sched = len(self.scenario.faults)
        self.get_logger().info(
            f'scenario {self.scenario.name!r}: {self.book.num_followers} followers, '
            f'{n_sched} scheduled fault entr{"y" if n_sched == 1 else "ies"} published; '
            f'listening on {topics.INJECTOR_COMMAND}')

    def _publish_fault_set(self, agent):
        """:param agent: follower id whose current fault set is published."""
        self._fault_pubs[agent].publish(String(data=json.dumps(self.book.fault_set(agent))))

    def _on_start(self, msg):
        """:param msg: std_msgs/String start signal JSON."""
        try:
            self.clock.on_start(msg.data)
        except Exception as exc:
            self.get_logger().warning(f'ignoring malformed start signal: {exc}')

    def _on_leader(self, msg):
        """:param msg: sensor_msgs/JointState leader state; only its stamp is used."""
        try:
            self.clock.on_leader_stamp(ns_from_stamp(msg.header.stamp))
        except Exception as exc:
            self.get_logger().warning(f'ignoring leader state with a bad stamp: {exc}')

    def _on_command(self, msg):
        """:param msg: std_msgs/String JSON fault command."""
        text = msg.data
        now = 0.0
        try:
            now = self.clock.now()
            cmd = parse_command(text, self.scenario.plant, self.book.num_followers, now)
            agents = self.book.apply(cmd)
            for a in agents:
                self._publish_fault_set(a)
        except CommandError as exc:
            self._report('rejected', str(exc), text, now, command_id(text))
        except Exception as exc:        # never die on input: report whatever went wrong
            self.get_logger().error(f'internal error handling a command: {exc!r}')
            self._report('rejected', f'internal error: {exc!r}', text, now, command_id(text))
        else:
            self._report('accepted', cmd.summary(), cmd.to_dict(), now, cmd.id,
                         seqs={a: self.book.seq(a) for a in agents})

    def _report(self, event, reason, command, now, cid, seqs=None):
        """Publish one event and log it.

        :param event: ``'accepted'`` or ``'rejected'``.
        :param reason: human-readable reason or summary.
        :param command: the parsed command dict, or the raw text.
        :param now: scenario time (s) the command was handled at.
        :param cid: the command's id, or None.
        :param seqs: for accepted commands, ``{agent: new seq}`` (logged only).
        """
        try:
            ev = {'event': event, 'reason': reason, 'command': command, 't': now}
            if cid is not None:
                ev['id'] = cid
            self._events.publish(String(data=json.dumps(ev)))
            if event == 'accepted':
                self.get_logger().info(f'accepted at t = {now:.3f} s: {reason} (seq {seqs})')
            else:
                shown = command if len(command) <= _LOG_TEXT_CHARS else \
                    command[:_LOG_TEXT_CHARS] + '...'
                self.get_logger().warning(f'rejected at t = {now:.3f} s: {reason}; command: '
                                          f'{shown!r}')
        except Exception as exc:
            self.get_logger().error(f'could not report a command event: {exc!r}')


def main(args=None):
    """Entry point of the ``fault_injector`` console script.

    :param args: command-line arguments for :func:`rclpy.init` (default ``sys.argv``).
    :returns: exit status: 0 on shutdown, 2 on a bad ``scenario`` parameter.
    """
    rclpy.init(args=args)
    node = None
    try:
        node = FaultInjector()
        rclpy.spin(node)
    except ScenarioError as exc:
        print(f'fault_injector: error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
