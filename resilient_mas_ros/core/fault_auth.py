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
Signed fault commands and fault sets: HMAC-SHA256 over canonical JSON (no ROS here).

With a shared key every fault command, and every fault set the injector publishes, carries::

    "auth": {"ts": <signer's wall time, s>, "nonce": "<hex>", "sig": "<hex HMAC-SHA256>"}

and, for a command bound to one run, ``"run": "<the run's id>"`` in that block as well.

``sig`` is the HMAC-SHA256, under the shared key, of the canonical JSON (:func:`canonical_json`:
sorted keys, no spaces, UTF-8, finite numbers only) of the whole object with ``auth.sig``
left out (``ts`` and ``nonce`` are signed too). A :class:`CommandVerifier` accepts a command
only if the signature is right, ``ts`` is within ``window`` s of its own clock, not before the
verifier was made, and the nonce was not seen within the window (replays are refused: within
one injector process by the nonce, into a restarted injector or a new run with the same key
file by the timestamp -- its nonce memory does not outlive the process, but a command signed
before the process came up is no command for it). A verifier of one run (``run``, the id in
run_scenario.sh's run.json) takes only commands bound to that run, so a command of another run
that shares the key file, replayed while both go on, is refused too; the same holds for the
fault sets the injector of such a run signs. A
:class:`FaultSetVerifier` (the follower's) accepts a fault set only if the signature is right,
it is addressed to its agent and it is newer (``(ts, seq)``) than the last one accepted, so an
old signed set replayed on the topic is refused too.

The key file holds the key as text (e.g. 64 hex digits from :func:`generate_key_file`); it must
not be readable by group or others (:func:`load_key` refuses it with a clear error).
"""
from collections import deque
import hashlib
import hmac
import json
import math
import os
import secrets
import stat
import time
from typing import Any, Callable, Deque, Optional, Set, Tuple, Union

from .errors import ResilientMasError

AUTH_KEY = 'auth'
DEFAULT_WINDOW = 30.0
"""Seconds a command's timestamp may differ from the verifier's clock."""
MIN_KEY_BYTES = 16
MAX_NONCE_CHARS = 64
MAX_NONCES = 200_000
"""Most nonces remembered at once (only validly signed commands are remembered)."""


class AuthError(ResilientMasError, ValueError):
    """A command or fault set is unsigned, badly signed, stale or replayed; message says why."""


class KeyFileError(ResilientMasError, ValueError):
    """The key file is missing, unreadable, too permissive or too short; message says why."""


def canonical_json(obj: Any) -> str:
    """
    Return the canonical JSON text of ``obj``: sorted keys, compact, UTF-8, finite numbers only.

    :raises ValueError: on NaN/Infinity or values JSON cannot hold.
    """
    return json.dumps(obj, sort_keys=True, separators=(',', ':'), ensure_ascii=False,
                      allow_nan=False)


def _mac(key: bytes, obj: dict) -> str:
    body = dict(obj)
    auth = dict(body.get(AUTH_KEY) or {})
    auth.pop('sig', None)
    body[AUTH_KEY] = auth
    return hmac.new(key, canonical_json(body).encode('utf-8'), hashlib.sha256).hexdigest()


def sign(obj: dict, key: bytes, ts: Optional[float] = None,
         nonce: Optional[str] = None, run: Optional[str] = None) -> dict:
    """
    Return a copy of the JSON object ``obj`` with an ``auth`` block (see the module doc).

    :param obj: a JSON-ready dict (its own ``auth``, if any, is replaced).
    :param key: the shared key (bytes).
    :param ts: signing time (s, wall clock); default now.
    :param nonce: default 16 random bytes as hex.
    :param run: the id of the run the command is for (signed with it), or None.
    """
    if not isinstance(obj, dict):
        raise TypeError(f'only JSON objects can be signed, got {type(obj).__name__}')
    out = {k: v for k, v in obj.items() if k != AUTH_KEY}
    out[AUTH_KEY] = {'ts': float(time.time() if ts is None else ts),
                     'nonce': secrets.token_hex(16) if nonce is None else nonce}
    if run:
        out[AUTH_KEY]['run'] = str(run)
    out[AUTH_KEY]['sig'] = _mac(key, out)
    return out


def sign_text(text: str, key: bytes, run: Optional[str] = None) -> str:
    """
    Return a fault command's text signed with ``key`` (bound to ``run``), if a JSON object.

    Anything else comes back unchanged: the injector then rejects it for what it is.
    """
    try:
        obj = json.loads(text)
    except (ValueError, RecursionError):
        return text
    if not isinstance(obj, dict):
        return text
    try:
        return json.dumps(sign(obj, key, run=run), allow_nan=False)
    except ValueError:
        return text


def check_signature(obj: Any, key: bytes) -> Tuple[float, str]:
    """
    Check the ``auth`` block of ``obj``; returns ``(ts, nonce)``.

    :raises AuthError: unsigned, malformed auth block, or a signature that does not match.
    """
    auth = obj.get(AUTH_KEY) if isinstance(obj, dict) else None
    if auth is None:
        raise AuthError('unsigned: this channel requires signed messages (a shared key)')
    if not isinstance(auth, dict) or set(auth) - {'run'} != {'ts', 'nonce', 'sig'}:
        raise AuthError('malformed signature block: auth must be {ts, nonce, sig} (and run)')
    ts, nonce, sig = auth['ts'], auth['nonce'], auth['sig']
    run = auth.get('run', '')
    if not isinstance(run, str) or len(run) > MAX_NONCE_CHARS or 'run' in auth and not run:
        raise AuthError(f'malformed signature block: run must be a string of 1..'
                        f'{MAX_NONCE_CHARS} characters')
    if isinstance(ts, bool) or not isinstance(ts, (int, float)) or not math.isfinite(ts):
        raise AuthError('malformed signature block: ts must be a number of seconds')
    if not isinstance(nonce, str) or not 8 <= len(nonce) <= MAX_NONCE_CHARS:
        raise AuthError(f'malformed signature block: nonce must be a string of 8..'
                        f'{MAX_NONCE_CHARS} characters')
    if not isinstance(sig, str):
        raise AuthError('malformed signature block: sig must be a hex string')
    try:
        want = _mac(key, obj)
    except (TypeError, ValueError):
        raise AuthError('bad signature') from None
    if not hmac.compare_digest(want, sig):
        raise AuthError('bad signature')
    return float(ts), nonce


def _check_run(obj: dict, run: Optional[str], foreign: str, unbound: str) -> None:
    """
    Raise AuthError unless the signed ``obj`` is bound to ``run`` (None: any run will do).

    ``foreign`` (bound to another run) and ``unbound`` are the messages, formatted with
    ``bound`` and ``run``.
    """
    bound = obj[AUTH_KEY].get('run')
    if run is not None and bound != run:
        raise AuthError(foreign.format(bound=bound, run=run)
                        + ': a replay from another run with the same key' if bound else
                        unbound.format(bound=bound, run=run))


def strip_auth(obj: dict) -> dict:
    """``obj`` without its ``auth`` block (a new dict)."""
    return {k: v for k, v in obj.items() if k != AUTH_KEY}


class CommandVerifier:
    """
    Verifies signed commands: signature, timestamp window and single use of nonces.

    :param key: shared key (bytes).
    :param window: seconds a timestamp may differ from ``clock()``.
    :param clock: wall clock in s (default :func:`time.time`).
    :param not_before: refuse commands signed before this time (s; default: ``clock()`` now,
        when the verifier is made).
    :param run: the id of this verifier's run: only commands bound to it are taken (None:
        commands of any run).
    """

    def __init__(self, key: bytes, window: float = DEFAULT_WINDOW,
                 clock: Callable[[], float] = time.time,
                 not_before: Optional[float] = None, run: Optional[str] = None) -> None:
        if not window > 0:
            raise ValueError(f'window must be > 0 s, got {window}')
        self.key, self.window, self.clock, self.run = key, float(window), clock, run or None
        self.not_before = float(clock() if not_before is None else not_before)
        self._seen: Set[str] = set()                      # nonces of accepted commands ...
        self._arrivals: Deque[Tuple[float, str]] = deque()   # ... (arrival, nonce), oldest first

    def verify(self, obj: dict) -> dict:
        """
        Check one decoded command; returns it without its ``auth`` block.

        :raises AuthError: with the reason only (unsigned, bad signature, stale, replayed).
        """
        ts, nonce = check_signature(obj, self.key)
        _check_run(obj, self.run, 'for run {bound}, not this run ({run})',
                   'not bound to this run ({run}): sign it for the run (resilient-mas inject '
                   '--run-dir DIR)')
        now = self.clock()
        if abs(now - ts) > self.window:
            raise AuthError(f"stale timestamp: signed {now - ts:+.1f} s from the injector's "
                            f'clock, more than the {self.window:g} s allowed (clocks out of '
                            'sync, or a replay)')
        if ts < self.not_before:
            raise AuthError(f'signed {self.not_before - ts:.1f} s before this injector came up: '
                            'a command for an earlier injector process or run, replayed')
        self._forget(now)
        if nonce in self._seen:
            raise AuthError('replayed nonce: this signed command was already received')
        if len(self._seen) >= MAX_NONCES:
            raise AuthError(f'overloaded: more than {MAX_NONCES} signed commands within '
                            f'{2 * self.window:g} s')
        self._seen.add(nonce)
        self._arrivals.append((now, nonce))
        return strip_auth(obj)

    def _forget(self, now: float) -> None:
        # A nonce that arrived at time a had |ts - a| <= window, so it could pass the
        # timestamp check again until a + 2 window: it is remembered that long.
        while self._arrivals and self._arrivals[0][0] < now - 2 * self.window:
            self._seen.discard(self._arrivals.popleft()[1])


class FaultSetVerifier:
    """
    The follower's check of fault sets: signed, for this agent, newer than the last.

    :param key: shared key (bytes).
    :param agent: this follower's id.
    :param run: the id of this follower's run: only sets bound to it are taken (None: any).
    """

    def __init__(self, key: bytes, agent: int, run: Optional[str] = None) -> None:
        self.key, self.agent, self.run = key, agent, run or None
        self.last: Optional[Tuple[float, int]] = None     # (ts, seq) of the last accepted set

    def verify(self, obj: dict) -> dict:
        """
        Check one decoded fault set; returns it without ``auth``.

        :raises AuthError: unsigned, bad signature, another agent's set, or not newer.
        """
        ts, _ = check_signature(obj, self.key)
        _check_run(obj, self.run, 'fault set of run {bound}, not of this run ({run})',
                   'fault set not bound to this run ({run})')
        if obj.get('agent') != self.agent:
            raise AuthError(f'fault set for agent {obj.get("agent")!r} on follower '
                            f"{self.agent}'s topic (a replay)")
        seq = obj.get('seq')
        if isinstance(seq, bool) or not isinstance(seq, int):
            raise AuthError('fault set without an integer seq')
        if self.last is not None and (ts, seq) <= self.last:
            raise AuthError(f'old fault set (seq {seq}, signed at {ts:.3f}) after seq '
                            f'{self.last[1]}: a replay')
        self.last = (ts, seq)
        return strip_auth(obj)


def key_id(key: bytes) -> str:
    """
    Return a short public name of ``key``: 12 hex digits, the same on every host with the key.

    ``HMAC-SHA256(key, "resilient_mas_ros key id")``: it tells two ends whether they share a key
    and says nothing about the key (nor, unlike a path, about the machine that holds it).
    """
    return hmac.new(key, b'resilient_mas_ros key id', hashlib.sha256).hexdigest()[:12]


def load_key(path: Union[str, 'os.PathLike[str]']) -> bytes:
    """
    Return the key in file ``path`` (bytes of its stripped text).

    :raises KeyFileError: missing/unreadable file, readable by group or others, or shorter
        than :data:`MIN_KEY_BYTES`.
    """
    path = os.fspath(path)
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError as exc:
        raise KeyFileError(f'cannot read fault key file {path}: {exc.strerror}') from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f'fault key file {path} is not a regular file')
        if st.st_mode & 0o077:
            raise KeyFileError(f'fault key file {path} is readable by group or others (mode '
                               f'{stat.S_IMODE(st.st_mode):04o}): chmod 600 {path}')
        data = os.read(fd, 4096)
    finally:
        os.close(fd)
    key = data.strip()
    if len(key) < MIN_KEY_BYTES:
        raise KeyFileError(f'fault key file {path} holds {len(key)} bytes, at least '
                           f'{MIN_KEY_BYTES} needed (make one with: resilient-mas inject keygen '
                           f'{path})')
    return key


def generate_key_file(path: Union[str, 'os.PathLike[str]']) -> bytes:
    """
    Write a new random key (64 hex digits) to ``path``, mode 0600; refuses to overwrite.

    :returns: the key (bytes).
    :raises KeyFileError: when the file exists or cannot be created.
    """
    path = os.fspath(path)
    key = secrets.token_hex(32)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise KeyFileError(f'{path} exists: not overwriting a key') from None
    except OSError as exc:
        raise KeyFileError(f'cannot create fault key file {path}: {exc.strerror}') from None
    with os.fdopen(fd, 'w') as fh:
        fh.write(key + '\n')
    return key.encode()
