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
A Foxglove WebSocket protocol client (what the Foxglove app speaks), for the live-view tests.

Written from the protocol specification (foxglove/ws-protocol, v1), with the ``websockets``
library: JSON text frames for ``serverInfo``/``advertise``/``subscribe``/client ``advertise``,
binary frames for message data (server: opcode 1, uint32 subscription id, uint64 log time,
payload; client: opcode 1, uint32 client channel id, payload).
"""
import json
import struct
import time

from websockets.exceptions import WebSocketException
from websockets.sync.client import connect

SUBPROTOCOLS = ['foxglove.sdk.v1', 'foxglove.websocket.v1']


class FoxgloveClient:
    """One client of the server at ``url``; keeps every channel advertised and message seen."""

    def __init__(self, url, timeout=60.0):
        deadline = time.monotonic() + timeout
        while True:
            try:
                self._conn = connect(url, subprotocols=SUBPROTOCOLS, open_timeout=10)
                self.ws = self._conn.__enter__()
                break
            except (OSError, WebSocketException) as exc:
                if time.monotonic() > deadline:
                    raise AssertionError(f'no Foxglove server at {url} within {timeout} s: '
                                         f'{exc}') from None
                time.sleep(0.2)
        self.channels = {}      # topic -> advertised channel dict
        self.server_info = None
        self.messages = {}      # topic -> [(log_time_ns, payload bytes)]
        self.subs = {}          # subscription id -> topic
        self.texts = []         # every other JSON frame (status, ...)

    def pump(self, seconds):
        """Read frames for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                frame = self.ws.recv(timeout=max(0.01, end - time.monotonic()))
            except TimeoutError:
                return
            except WebSocketException as exc:
                raise AssertionError(f'the server closed the connection: {exc}') from None
            if isinstance(frame, bytes):
                if frame[0] == 1:
                    sid, t = struct.unpack_from('<IQ', frame, 1)
                    self.messages.setdefault(self.subs.get(sid), []).append((t, frame[13:]))
                continue
            msg = json.loads(frame)
            if msg.get('op') == 'serverInfo':
                self.server_info = msg
            elif msg.get('op') == 'advertise':
                for ch in msg['channels']:
                    self.channels[ch['topic']] = ch
            else:
                self.texts.append(msg)

    def wait_for(self, what, predicate, timeout=60.0):
        """Pump until ``predicate()`` holds; fail naming ``what`` after ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < deadline, f'{what} within {timeout} s (channels: ' \
                f'{sorted(self.channels)}, messages: ' \
                f'{ {k: len(v) for k, v in self.messages.items()} })'
            self.pump(0.2)

    def subscribe(self, *topic_names):
        subs = []
        for topic in topic_names:
            sid = len(self.subs) + 1
            self.subs[sid] = topic
            subs.append({'id': sid, 'channelId': self.channels[topic]['id']})
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))

    def advertise(self, channel_id, topic, schema_name='std_msgs/msg/String'):
        self.ws.send(json.dumps({'op': 'advertise', 'channels': [
            {'id': channel_id, 'topic': topic, 'encoding': 'json', 'schemaName': schema_name}]}))

    def publish(self, channel_id, obj):
        self.ws.send(struct.pack('<BI', 1, channel_id) + json.dumps(obj).encode())

    def close(self):
        self._conn.__exit__(None, None, None)
