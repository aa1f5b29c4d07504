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

Run: ``scripts/fault_injector.sh SCENARIO`` or
``ros2 run resilient_mas_ros fault_injector --ros-args -p scenario:=<file.yaml or name>``.
"""
import json
import sys

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from .. import topics
from . import qos
from ..core.errors import ScenarioError
from ..core.fault_commands import CommandError, FaultBook, RunClock, command_id, parse_command
from ..core.scenario import load_scenario
from .node_support import lock_parameters, ns_from_stamp, resolve_scenario, run_node

_LOG_TEXT_CHARS = 300     # commands are logged truncated to this many characters


class FaultInjector(Node):
    """Validates fault commands and publishes per-follower fault sets; see the module doc."""

    def __init__(self, **kwargs):
        """Load the scenario, publish the scheduled fault sets, then listen for commands.

        :param kwargs: passed to :class:`rclpy.node.Node` (e.g. ``context``).
        :raises ScenarioError: when the ``scenario`` parameter is empty, not a string or names
            a bad scenario file.
        """
        super().__init__('fault_injector', **kwargs)
        self.done = None          # run_node: runs until shut down
        try:
            self.declare_parameter('scenario', '', ParameterDescriptor(
                description='scenario YAML path or name in config/ (plant, team size, '
                'scheduled faults)',
                read_only=True))
        except ParameterException as exc:
            raise ScenarioError('scenario', f'parameter must be a string path ({exc})') from None
        path = self.get_parameter('scenario').value
        if not path:
            raise ScenarioError('scenario', 'parameter is required: pass --ros-args -p '
                                'scenario:=<file.yaml or name in config/>')
        lock_parameters(self)
        self.scenario = load_scenario(resolve_scenario(path))
        self.book = FaultBook.from_scenario(self.scenario)
        self.clock = RunClock()

        self._fault_pubs = {
            a: self.create_publisher(String, topics.follower_topic(a, topics.FAULTS),
                                     qos.LATCHED_QOS)
            for a in self.book.agents}
        self._events = self.create_publisher(String, topics.INJECTOR_EVENTS, qos.EVENTS_QOS)
        for a in self.book.agents:
            self._publish_fault_set(a)
        self.create_subscription(String, topics.START, self._on_start, qos.LATCHED_QOS)
        # only the newest leader stamp matters ("now"): a depth-1 reader costs least
        self.create_subscription(JointState, topics.LEADER_STATE, self._on_leader,
                                 qos.LATEST_QOS)
        # Created last: a client that sees this subscription knows the scheduled sets are out.
        self.create_subscription(String, topics.INJECTOR_COMMAND, self._on_command,
                                 qos.COMMAND_QOS)
        self.get_logger().info(
            f'scenario {self.scenario.name!r}: published the scheduled fault sets of '
            f'{self.book.num_followers} followers ({len(self.scenario.faults)} faults in all); '
            f'listening on {topics.INJECTOR_COMMAND}')

    def _publish_fault_set(self, agent):
        """Publish one follower's current fault set (latched).

        :param agent: follower id.
        """
        self._fault_pubs[agent].publish(String(data=json.dumps(self.book.fault_set(agent))))

    def _on_start(self, msg):
        """Take the start signal (scenario time origin).

        :param msg: std_msgs/String start signal JSON.
        """
        try:
            self.clock.on_start(msg.data)
        except Exception as exc:
            self.get_logger().warning(f'ignoring malformed start signal: {exc}')

    def _on_leader(self, msg):
        """Advance scenario time to the leader sample's stamp.

        :param msg: sensor_msgs/JointState leader state; only its stamp is used.
        """
        try:
            self.clock.on_leader_stamp(ns_from_stamp(msg.header.stamp))
        except Exception as exc:
            self.get_logger().warning(f'ignoring leader state with a bad stamp: {exc}')

    def _on_command(self, msg):
        """Validate and apply one command, publish the changed fault sets, report an event.

        :param msg: std_msgs/String JSON fault command.
        """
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
    return run_node(FaultInjector, args)


if __name__ == '__main__':
    sys.exit(main())
