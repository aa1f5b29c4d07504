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
The live view (resilient_mas_ros.nodes.live_view) of a real run, seen by a Foxglove client.

``run_scenario.sh --live PORT``: the client gets every team topic as a ``ros2msg``/CDR channel
that decodes to the messages the team sent, the tracking-error series, and its fault command
(Foxglove's Publish panel: std_msgs/String JSON on /fault_injector/command) reaches the
injector signed with the run's key; a publication on another topic is refused. With an open
channel the command goes unsigned.
"""
import json
import re
import signal
import socket
import subprocess

from diagnostic_msgs.msg import DiagnosticArray
from foxglove_client import FoxgloveClient
import pytest
from rclpy.serialization import deserialize_message
from ros_peer import Peer
from ros_procs import node_cmd, Procs, ROOT
from sensor_msgs.msg import JointState
from std_msgs.msg import String

pytestmark = [pytest.mark.ros, pytest.mark.realtime]


def _free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


class _LoggedClient(FoxgloveClient):
    """A client whose failed waits also show the run's output and its nodes' log tails."""

    def __init__(self, url, run, out):
        self.run, self.out = run, out
        try:
            super().__init__(url, timeout=120)
        except AssertionError as exc:
            raise AssertionError(f'{exc}\n{self.run_output()}') from None

    def wait_for(self, what, predicate, timeout=60.0):
        try:
            super().wait_for(what, predicate, timeout)
        except AssertionError as exc:
            raise AssertionError(f'{exc}\n{self.run_output()}') from None

    def run_output(self):
        if self.run.poll() is None:
            self.run.send_signal(signal.SIGINT)
        try:
            _, err = self.run.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            self.run.kill()
            _, err = self.run.communicate()
        text = [f'run_scenario.sh exit {self.run.returncode}, stderr tail:\n{err[-3000:]}']
        for name in ('live_view', 'leader', 'monitor'):
            log = self.out / 'logs' / f'{name}.log'
            if log.exists():
                text.append(f'--- {name}.log tail:\n' + log.read_text(errors='replace')[-3000:])
        return '\n'.join(text)


def _stamp_ns(msg):
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def _watch_the_team(topic_names):
    """Return a Peer whose executor spins in a thread, and {topic: {stamp: position}} it fills."""
    from resilient_mas_ros.nodes import qos
    peer = Peer('watcher')
    seen = {t: {} for t in topic_names}
    for t in topic_names:
        peer.node.create_subscription(
            JointState, t, lambda m, t=t: seen[t].__setitem__(_stamp_ns(m), tuple(m.position)),
            qos.STATE_QOS)
    peer.spin_in_thread()
    return peer, seen


def _live_view_statuses(client):
    """Return the live view's /diagnostics statuses the client got, in order."""
    out = []
    for _, raw in client.messages.get('/diagnostics', []):
        out += [st for st in deserialize_message(raw, DiagnosticArray).status
                if st.name == '/live_view: live view']
    return out


def _live_view_status(client):
    """Return the messages of the live view's statuses the client got, in order."""
    return [st.message for st in _live_view_statuses(client)]


def _injector_matched(client):
    """Tell whether the live view's last status says its command writer reaches an injector."""
    last = _live_view_statuses(client)[-1:]
    return bool(last) and any(kv.key == 'injectors' and kv.value != '0' for kv in last[0].values)


def _answer(client, ident):
    for _, raw in client.messages.get('/fault_injector/events', []):
        ev = json.loads(deserialize_message(raw, String).data)
        if ev.get('id') == ident:
            return ev
    return None


def test_a_run_served_live_to_a_foxglove_client_with_its_fault_channel(ros_env, tmp_path):
    """
    The signed case: a keyed run's live view, a client subscribed and publishing.

    Every team topic on the graph is advertised; what the client gets decodes to what the team
    published, value for value at the same stamps (an rclpy reader beside it); the live view
    says on /diagnostics that it signs its clients' commands; the client's command is accepted.
    """
    from resilient_mas_ros import topics

    port = _free_port()
    out = tmp_path / 'run'
    compared = ('/leader/state', '/follower_2/shared')
    peer, seen = _watch_the_team(compared)
    run = subprocess.Popen(['bash', str(ROOT / 'scripts' / 'run_scenario.sh'),
                            'config/paper_theorem4.yaml', '--mode', 'realtime', '--duration',
                            '20', '--rate', '20', '--live', str(port), '--no-record', '--json',
                            '--out', str(out)], cwd=ROOT, env=ros_env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    client = None
    try:
        client = _LoggedClient(f'ws://127.0.0.1:{port}', run, out)
        team = ['/leader/state', '/follower_2/shared', '/monitor/index', '/diagnostics',
                '/fault_injector/events', '/live/tracking_error']
        client.wait_for('the team topics advertised',
                        lambda: all(t in client.channels for t in team), 120)
        assert 'clientPublish' in client.server_info['capabilities']
        state = client.channels['/leader/state']
        assert (state['encoding'], state['schemaEncoding'], state['schemaName']) == \
            ('cdr', 'ros2msg', 'sensor_msgs/msg/JointState')
        assert state['schema'].startswith('# This is a message that holds data to describe')
        client.subscribe('/leader/state', '/follower_2/shared', '/live/tracking_error',
                         '/fault_injector/events', '/diagnostics', '/monitor/index')
        # the team's topics are advertised once their nodes exist, before the start: beside
        # other teams the start can come a minute later (the run ending first closes the
        # connection, which fails at once)
        client.wait_for('leader states and tracking errors', lambda: len(
            client.messages.get('/leader/state', [])) >= 20 and len(
            client.messages.get('/live/tracking_error', [])) >= 5, 180)
        x0 = deserialize_message(client.messages['/leader/state'][-1][1], JointState)
        assert len(x0.position) == 4 and x0.header.stamp.sec > 0
        client.wait_for('the monitor index', lambda: client.messages.get('/monitor/index'), 60)
        idx = deserialize_message(client.messages['/monitor/index'][-1][1], JointState)
        assert list(idx.name) == ['index', 'follower_1', 'follower_2', 'follower_3',
                                  'follower_4'], idx.name   # the index, then each term of it
        assert abs(idx.position[0] - sum(idx.position[1:])) <= 1e-9 * idx.position[0]
        # every team topic on the graph is a channel (the command topic: the client's to send)
        on_graph = sorted(t for t, _ in peer.node.get_topic_names_and_types()
                          if topics.is_team_topic(t) and t != topics.INJECTOR_COMMAND)
        assert len(on_graph) > 20, on_graph
        client.wait_for('every team topic on the graph advertised',
                        lambda: set(on_graph) <= set(client.channels), 30)
        series = json.loads(client.messages['/live/tracking_error'][-1][1])
        assert set(series) == {'t', 'follower_1', 'follower_2', 'follower_3', 'follower_4'}
        assert all(v >= 0 for v in series.values())
        # a fault command from the client: signed by the live view, accepted by the injector
        client.advertise(7, '/fault_injector/command')
        client.advertise(8, '/leader/state', 'sensor_msgs/msg/JointState')
        client.wait_for("the live view's command writer matched by the injector",
                        lambda: _injector_matched(client), 60)
        client.publish(8, {'position': [9.0, 9.0, 9.0, 9.0]})   # refused: not the command topic
        client.publish(7, {'data': json.dumps({'id': 'from-foxglove', 'command': 'set',
                                               'agent': 2, 'channel': 'sensor',
                                               'profile': 'bias', 'value': 0.5})})
        client.wait_for("the injector's answer to the client's command",
                        lambda: _answer(client, 'from-foxglove') is not None, 60)
        ev = _answer(client, 'from-foxglove')
        assert ev['event'] == 'accepted', ev
        assert any('client fault commands signed by this node with key' in m
                   for m in _live_view_status(client)), _live_view_status(client)
        # the bytes served are the team's messages: the same values at the same stamps
        for topic in compared:
            served = {_stamp_ns(m): tuple(m.position) for m in (
                deserialize_message(raw, JointState) for _, raw in client.messages[topic])}
            common = sorted(set(served) & set(seen[topic]))
            assert len(common) >= 10, (topic, len(served), len(seen[topic]))
            assert all(served[k] == seen[topic][k] for k in common), topic
        # the rclpy reader leaves before the team does: a participant that sees a team's
        # writers go is where the middleware's teardown deadlock strikes (ros_peer.Peer.close)
        peer.close()
        stdout, stderr = run.communicate(timeout=240)
    finally:
        peer.close()
        if client is not None:
            client.close()
        if run.poll() is None:
            run.kill()
            run.communicate()
    assert run.returncode == 0, stderr[-3000:]
    assert f'live view: ws://127.0.0.1:{port}' in stderr
    log = (out / 'logs' / 'live_view.log').read_text()
    assert re.search(r'signs its clients\' fault commands with key [0-9a-f]{12}', log), log
    assert 'fault command of client 1 sent (signed for it)' in log, log
    assert 'refused a publication of client 1 on /leader/state' in log, log
    assert json.loads(stdout.strip().splitlines()[-1])['tainted'] is False


def test_an_open_channel_live_view_passes_a_clients_command_unsigned(ros_env, tmp_path):
    """
    The open case: an injector without a key, a live view with ``open_channel:=true``.

    The client's command reaches the injector unsigned and is answered on
    /fault_injector/events; the live view says on /diagnostics that it passes them unsigned.
    """
    port = _free_port()
    procs = Procs(ros_env, tmp_path / 'logs')
    client = None
    try:
        procs.start('fault_injector', node_cmd('fault_injector', {
            'scenario': str(ROOT / 'config' / 'paper_theorem4.yaml')}))
        procs.start('live_view', node_cmd('live_view', {'port': port, 'open_channel': True}))
        client = FoxgloveClient(f'ws://127.0.0.1:{port}', timeout=120)
        client.wait_for('the events and /diagnostics advertised', lambda: {
            '/fault_injector/events', '/diagnostics'} <= set(client.channels), 120)
        assert 'clientPublish' in client.server_info['capabilities']
        client.subscribe('/fault_injector/events', '/diagnostics')
        client.advertise(7, '/fault_injector/command')
        # the live view sends a client's command only to a matched injector (volatile: one
        # matched later would never get it); its status says when it has one
        client.wait_for("the live view's command writer matched by the injector",
                        lambda: _injector_matched(client), 60)
        client.publish(7, {'data': json.dumps({'id': 'open-one', 'command': 'list'})})
        client.wait_for("the injector's answer to the client's command",
                        lambda: _answer(client, 'open-one') is not None, 60)
        assert _answer(client, 'open-one')['event'] == 'accepted'
        client.wait_for('the live view status', lambda: _live_view_status(client), 30)
        assert 'client fault commands unsigned (open channel)' in _live_view_status(client)[-1]
        log = procs.log('live_view')
        assert 'clients may publish unsigned fault commands (open channel)' in log, log
        assert 'fault command of client 1 sent' in log and 'signed for it' not in log, log
    finally:
        if client is not None:
            client.close()
        procs.stop_all()
