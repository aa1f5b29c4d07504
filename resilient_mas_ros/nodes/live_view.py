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
Live view node: the team over the Foxglove WebSocket protocol, for Foxglove (or its forks).

Serves, with the Foxglove SDK's WebSocket server (``foxglove-sdk``, compiled Rust), every team
topic (:func:`~resilient_mas_ros.topics.is_team_topic`: ``/mas``, ``/leader``, ``/follower_*``,
``/monitor``, ``/fault_injector`` and ``/diagnostics``) as a channel with the schema and
payload of the recording: ``ros2msg`` definitions (:mod:`..recording.msgdef`) and the CDR
bytes as they came off the wire (raw subscriptions, like the recorder's), so Foxglove's own
panels decode them. Topics that appear later are served as they appear. Beside them, one
JSON channel for plots, ``/live/tracking_error``: ``{"t": s, "follower_<i>": |x_i - x_0|}``
from the ground truths and the leader state, at ``series_rate`` Hz.

It never slows the team: it takes what arrived every ``TAKE_S`` s, in one pass over its
subscriptions (:class:`.stepping.PolledInputs`: no executor wake-up per message), hands the
bytes to the server and returns; the server keeps at most ``backlog`` messages per client and
drops the oldest for a slow client. A message's log time is when it was taken (at most
``TAKE_S`` after it arrived; its own header stamp is in the payload). It binds
``host`` (default 127.0.0.1, this machine only; another address is logged as a warning: the
team's data, and with a key its fault channel, are then open to that network).

Faults from the live view: a client may publish ``std_msgs/msg/String`` (JSON ``{"data":
"<command>"}``, Foxglove's Publish panel) on ``/fault_injector/command`` only when this node was
given the run's key (``fault_key``: it signs each command for the client, and says so in its
log and on ``/diagnostics``) or ``open_channel:=true`` (an unsigned channel); otherwise client
publishing is not offered. Any other client topic is refused.

Parameters: ``port`` (8765), ``host``, ``fault_key``, ``open_channel``, ``backlog``,
``series_rate``, ``poll_interval``.

Usage::

    python -m resilient_mas_ros.nodes.live_view --ros-args -p port:=8765
"""
import ipaddress
import json
import threading
import time

from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from . import qos
from .channel import RUN_ID_DESCRIPTION
from .diagnostics import Diagnostics
from .lifecycle import run_node
from .messages import message_class
from .run_params import declare_node_parameters, lock_parameters, RunError
from .stepping import PollingNode
from .. import topics
from ..core.fault_auth import key_id, load_key, sign_text
from ..core.metrics import tracking_error
from ..recording import msgdef

NODE = topics.LIVE_VIEW_NODE
TAKE_S = 0.02   # s between takes of what arrived (a 10 ms step's messages wait for at most two)
SERIES = '/live/tracking_error'
LIVE_PARAMETERS = (
    ('port', 8765, 'TCP port of the Foxglove WebSocket server', (1, 65535)),
    ('host', '127.0.0.1', 'address the server binds (127.0.0.1: this machine only)'),
    ('fault_key', '', "the run's key file: sign the clients' fault commands ('' = none)"),
    ('run_id', '', RUN_ID_DESCRIPTION),
    ('open_channel', False, 'accept unsigned client fault commands (no key: an open channel)'),
    ('backlog', 1024, 'messages kept per client; the oldest is dropped for a slow client',
     (1, 1_000_000)),
    ('series_rate', 10.0, 'Hz of the /live/tracking_error series', (0.1, 1000.0)),
    ('poll_interval', 0.5, 's between looks at the graph for new topics', (0.05, 60.0)),
)


def _is_loopback(host):
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == 'localhost'


class LiveViewNode(PollingNode):
    """Serves the team's topics to Foxglove WebSocket clients; signs their fault commands."""

    def __init__(self):
        super().__init__(NODE)
        import foxglove
        from foxglove.websocket import Capability
        self.foxglove = foxglove
        p = declare_node_parameters(self, LIVE_PARAMETERS)
        lock_parameters(self)
        log = self.get_logger()
        self.key = load_key(p['fault_key']) if p['fault_key'] else None
        self.run_id = p['run_id'] or None
        if self.key is not None and p['open_channel']:
            raise RunError('give fault_key or open_channel:=true, not both')
        self.publishing = self.key is not None or bool(p['open_channel'])
        self.channels = {}         # ROS topic -> foxglove Channel
        self.subs = {}             # ROS topic -> subscription
        self.ignored = {topics.INJECTOR_COMMAND}   # the injector is its only reader
        self.client_topics = {}    # (client id, client channel id) -> topic
        self.lock = threading.Lock()
        self.commands = {'sent': 0, 'refused': 0}
        self.client_subscriptions = 0     # clients' subscriptions to channels, now
        self.leader = None
        self.errors = {}
        self.pub_command = self.create_publisher(String, topics.INJECTOR_COMMAND,
                                                 qos.COMMAND_QOS) if self.publishing else None
        host, port = p['host'], int(p['port'])
        try:
            self.server = foxglove.start_server(
                name='resilient_mas_ros', host=host, port=port,
                capabilities=[Capability.ClientPublish] if self.publishing else [],
                supported_encodings=['json'], server_listener=self,
                message_backlog_size=int(p['backlog']))
        except Exception as exc:   # the SDK raises its own error types (port in use, ...)
            raise RunError(f'cannot serve on {host}:{port}: {exc}') from None
        self.series = foxglove.Channel(SERIES, schema={
            'type': 'object', 'title': 'tracking error |x_i - x_0| per follower',
            'properties': {'t': {'type': 'number'}}, 'additionalProperties': {'type': 'number'}})
        self.url = f'ws://{host}:{self.server.port}'
        log.info(f'live view: {self.url} (Foxglove: open connection, Foxglove WebSocket)')
        if not _is_loopback(host):
            log.warning(f"live view bound to {host}, not this machine only: the team's data"
                        + (' and its fault channel are' if self.publishing else ' is')
                        + ' open to that network')
        if self.key is not None:
            log.info(f"live view signs its clients' fault commands with key {key_id(self.key)}")
        elif self.publishing:
            log.warning('live view: clients may publish unsigned fault commands (open channel)')
        self.diag = Diagnostics(self)
        self.create_timer(TAKE_S, self.polled.take)
        self.create_timer(p['poll_interval'], self.poll_graph)
        self.create_timer(1.0 / p['series_rate'], self.publish_series)
        self.create_timer(1.0, self.publish_status)
        self.done = None
        self.poll_graph()

    # --- team topics -> channels -----------------------------------------------------------

    def poll_graph(self):
        """Serve every new team topic that has a publisher."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subs or topic in self.ignored or not topics.is_team_topic(topic):
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if infos:
                self._serve(topic, types[0], infos)

    def _serve(self, topic, type_name, infos):
        from .recorder import subscription_qos
        try:
            cls = message_class(type_name)
            definition = msgdef.full_text(type_name)
        except (ImportError, AttributeError, msgdef.DefinitionNotFoundError, OSError) as exc:
            self.get_logger().warning(f'not serving {topic} [{type_name}]: {exc}')
            self.ignored.add(topic)
            return
        fg = self.foxglove
        channel = fg.Channel(topic, message_encoding='cdr', schema=fg.Schema(
            name=type_name, encoding='ros2msg', data=definition.encode()))
        log = channel.log
        now = time.time_ns
        track = self._tracker(topic, cls)

        def on_message(data):
            log(data, log_time=now())
            if track is not None:
                track(data)
        self.subs[topic] = self.polled.add(self.create_subscription(
            cls, topic, on_message, subscription_qos(infos, 100), raw=True), on_message)
        self.channels[topic] = channel

    def _tracker(self, topic, cls):
        """Return the decoder of the tracking-error series for ``topic``, or None."""
        if cls is not JointState:
            return None
        if topic == topics.LEADER_STATE:
            def leader(data):
                self.leader = list(deserialize_message(data, JointState).position)
            return leader
        agent, relative = topics.split_follower_topic(topic) or (None, None)
        if relative == topics.EVAL_GROUND_TRUTH:
            name = topics.follower_ns(agent)[1:]

            def follower(data):
                x, x0 = deserialize_message(data, JointState).position, self.leader
                if x0 is not None and len(x) == len(x0):
                    self.errors[name] = tracking_error(x, x0)
            return follower
        return None

    def publish_series(self):
        if self.errors:
            self.series.log(dict(sorted(self.errors.items()), t=time.time()))

    # --- clients (callbacks from the Foxglove server's threads) -----------------------------

    def on_subscribe(self, client, channel):
        with self.lock:
            self.client_subscriptions += 1

    def on_unsubscribe(self, client, channel):
        with self.lock:
            self.client_subscriptions -= 1

    def on_client_advertise(self, client, channel):
        with self.lock:
            self.client_topics[(client.id, channel.id)] = channel.topic

    def on_client_unadvertise(self, client, client_channel_id):
        with self.lock:
            self.client_topics.pop((client.id, client_channel_id), None)

    def on_message_data(self, client, client_channel_id, data):
        with self.lock:
            topic = self.client_topics.get((client.id, client_channel_id))
        log = self.get_logger()
        if topic != topics.INJECTOR_COMMAND or self.pub_command is None:
            self.commands['refused'] += 1
            log.warning(f'live view: refused a publication of client {client.id} on {topic} '
                        f'(clients may publish only on {topics.INJECTOR_COMMAND}, and only with '
                        "the run's key or an open channel)")
            return
        try:
            text = json.loads(data)['data']
            if not isinstance(text, str):
                raise TypeError
        except (ValueError, KeyError, TypeError):
            self.commands['refused'] += 1
            log.warning(f'live view: client {client.id} sent no std_msgs/String JSON '
                        '({"data": "..."}) on the command topic')
            return
        if self.key is not None:
            text = sign_text(text, self.key, run=self.run_id)
        if self.pub_command.get_subscription_count() == 0:   # volatile: nobody would get it
            self.commands['refused'] += 1
            log.warning(f'live view: fault command of client {client.id} not sent: no fault '
                        f'injector reads {topics.INJECTOR_COMMAND} yet')
            return
        self.pub_command.publish(String(data=text))
        self.commands['sent'] += 1
        log.info(f'live view: fault command of client {client.id} sent'
                 + (' (signed for it)' if self.key is not None else ''))

    def publish_status(self):
        mode = (f'signed by this node with key {key_id(self.key)}' if self.key is not None else
                'unsigned (open channel)' if self.publishing else 'not accepted')
        self.diag.set('warn' if self.publishing and self.key is None else 'ok', 'live view',
                      f'serving {len(self.channels)} topics at {self.url}; client fault '
                      f'commands {mode}', url=self.url, topics=len(self.channels),
                      subscriptions=self.client_subscriptions,
                      commands_sent=self.commands['sent'],
                      commands_refused=self.commands['refused'],
                      injectors=self.pub_command.get_subscription_count()
                      if self.pub_command is not None else 0)

    def finish(self):
        self.server.stop()


def main(args=None):
    """Entry point: serve until stopped (SIGINT/SIGTERM)."""
    return run_node(LiveViewNode, args)


if __name__ == '__main__':
    import sys
    sys.exit(main())
