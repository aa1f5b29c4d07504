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
Authenticated team messages: a MAC on every state sample and coordination object (no ROS here).

With the run's key (the key file of the fault channel, :mod:`.fault_auth`) the team's own
messages carry a message authentication code that receivers check before they use a sample:

- **State samples** (``sensor_msgs/JointState``: the leader's state, the shared vectors, the
  followers' measurements and telemetry): the tag is HMAC-SHA-256 truncated to 128 bits (the
  truncation of RFC 4868) over the topic name, the stamp and the values (``position`` as
  little-endian float64), under a key derived from the run's key for this use only. It travels in
  ``effort`` as four integers below 2**32 (exactly representable as float64, so ``ros2 topic
  echo`` shows them as they are); ``header.frame_id`` stays a frame, ``position`` the state.
- **Coordination objects** (the start signal, the ready announcements: JSON in
  ``std_msgs/String``): the object carries ``"mac"``, the same truncated HMAC as 32 hex digits
  over the topic name and the canonical JSON of the object without it.

The topic is signed, so a sample of one stream cannot be replayed on another, and the stamp, so
it cannot stand for another step; a receiver that keeps only the newest sample of a sender also
refuses one older than the newest it accepted (:class:`NewestStamp`). A sample of the right
stamp and values replayed as it was is the sample itself: harmless.
"""
import hmac
import json
import struct
from typing import Dict, Hashable, Optional, Sequence, Tuple

from .errors import CoordinationError
from .fault_auth import canonical_json

TAG_WORDS = 4
"""32-bit words of a state sample's tag (in ``effort``): 128 bits."""
MAC_KEY = 'mac'
"""The key of a coordination object's MAC."""
_STAMP = struct.Struct('<q')
_WORDS = struct.Struct(f'<{TAG_WORDS}I')
_TAG = struct.Struct(f'<{TAG_WORDS}d')     # the tag as it lies in effort, on the wire


class TeamAuthError(CoordinationError):
    """A team message without a valid MAC: the message says why (one line)."""


def _topic_bytes(topic: str) -> bytes:
    return topic.encode('utf-8') + b'\0'


class TeamAuth:
    """
    Signs and checks the team's messages under one run key (``key``: the key file's bytes).

    The MAC key is derived from the run's key (HMAC of a fixed label), so a tag of a team
    message can never pass for a fault command's signature, nor the other way round.
    """

    def __init__(self, key: bytes) -> None:
        self._key = hmac.digest(key, b'resilient_mas_ros team messages v1', 'sha256')

    # -- state samples ---------------------------------------------------------------------
    def state_words(self, topic: bytes, stamp_ns: int, values_le: bytes) -> Tuple[int, ...]:
        """
        Return the tag of a state sample as TAG_WORDS unsigned 32-bit integers.

        :param topic: the fully resolved topic name, UTF-8 with a closing NUL
            (:meth:`topic_key`).
        :param values_le: the values as little-endian float64 bytes (CDR's own layout).
        """
        d = hmac.digest(self._key, b'S' + topic + _STAMP.pack(stamp_ns) + values_le, 'sha256')
        return _WORDS.unpack_from(d)

    @staticmethod
    def topic_key(topic: str) -> bytes:
        """Return the form of a topic name that :meth:`state_words` signs."""
        return _topic_bytes(topic)

    def check_state(self, topic: bytes, stamp_ns: int, values_le: bytes,
                    tag_le: bytes) -> Optional[str]:
        """
        Return why a state sample is not authentic (None: it is).

        :param tag_le: the sample's ``effort`` as little-endian float64 bytes (as on the wire;
            :func:`tag_bytes` makes them from floats).
        """
        if len(tag_le) != _TAG.size:
            return (f'no MAC ({len(tag_le) // 8} values in effort, want the {TAG_WORDS}-word '
                    'tag): unauthenticated, dropped')
        want = _TAG.pack(*self.state_words(topic, stamp_ns, values_le))
        if not hmac.compare_digest(want, bytes(tag_le)):
            return 'bad MAC (forged, or signed with another key): dropped'
        return None

    # -- coordination objects (JSON text) --------------------------------------------------
    def _json_mac(self, topic: str, obj: dict) -> str:
        body = {k: v for k, v in obj.items() if k != MAC_KEY}
        text = canonical_json(body).encode('utf-8')
        return hmac.digest(self._key, b'J' + _topic_bytes(topic) + text, 'sha256')[:16].hex()

    def sign_json(self, topic: str, obj: dict) -> str:
        """Return the JSON text of ``obj`` with its MAC (``"mac"``) for ``topic``."""
        out = {k: v for k, v in obj.items() if k != MAC_KEY}
        out[MAC_KEY] = self._json_mac(topic, out)
        return json.dumps(out, sort_keys=True, allow_nan=False)

    def check_json(self, topic: str, text: str) -> None:
        """
        Check the MAC of a coordination object's JSON ``text`` received on ``topic``.

        :raises TeamAuthError: not a JSON object, no MAC, or a MAC that does not match.
        """
        try:
            obj = json.loads(text)
        except (ValueError, RecursionError):
            raise TeamAuthError('not JSON: unauthenticated, dropped') from None
        if not isinstance(obj, dict) or not isinstance(obj.get(MAC_KEY), str):
            raise TeamAuthError(f'no MAC ("{MAC_KEY}"): unauthenticated, dropped')
        try:
            want = self._json_mac(topic, obj)
        except (TypeError, ValueError):
            raise TeamAuthError('bad MAC (a body that cannot be signed): dropped') from None
        if not hmac.compare_digest(want, obj[MAC_KEY]):
            raise TeamAuthError('bad MAC (forged, or signed with another key): dropped')


class NewestStamp:
    """The newest stamp accepted per sender: an older authentic sample is a replay."""

    def __init__(self) -> None:
        self._newest: Dict[Hashable, int] = {}

    def admit(self, sender: Hashable, stamp_ns: int) -> bool:
        """Tell whether ``stamp_ns`` is not older than ``sender``'s newest; note it if so."""
        last = self._newest.get(sender)
        if last is not None and stamp_ns < last:
            return False
        self._newest[sender] = stamp_ns
        return True


def tag_bytes(effort: Sequence[float]) -> bytes:
    """Return a decoded sample's ``effort`` as the bytes :meth:`TeamAuth.check_state` takes."""
    return _TAG.pack(*effort) if len(effort) == TAG_WORDS else b'\0' * (8 * len(effort))


def team_auth(key: Optional[bytes]) -> Optional[TeamAuth]:
    """Return a :class:`TeamAuth` for ``key``, None without one (an open run)."""
    return TeamAuth(key) if key else None


__all__ = ['TAG_WORDS', 'MAC_KEY', 'TeamAuth', 'TeamAuthError', 'NewestStamp', 'tag_bytes',
           'team_auth']
