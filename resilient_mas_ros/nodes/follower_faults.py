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
A follower's faults on the node side: the fault set it takes, the fault estimates it reports.

:class:`FaultSetInput`: the fault set the injector latches for this follower, verified when the
channel is keyed (a forged or replayed one is ignored, counted and reported) and applied to
its agent. :class:`FaultEstimateStatus`: its 'fault estimate' status on /diagnostics, WARN
while an estimate is large (:class:`~resilient_mas_ros.core.resilience.FaultEstimateCheck`).
"""
import json
import math

from .run_params import RunError
from ..core.fault_auth import AuthError, FaultSetVerifier
from ..core.resilience import FaultEstimateCheck


class FaultSetInput:
    """
    The fault sets of follower ``agent_id`` (``key``: the channel's key, None: open).

    With ``run`` (the run's id) only sets bound to that run are taken.
    """

    STATUS = 'fault sets'

    def __init__(self, node, key, agent_id, run=None):
        self.node = node
        self.verifier = FaultSetVerifier(key, agent_id, run=run) if key is not None else None
        self.rejected = 0

    def announce(self, diag):
        """Say on /diagnostics whether fault sets are verified."""
        if self.verifier is None:
            diag.warn(self.STATUS, 'fault sets are not verified (no fault_key): anyone on the '
                      'domain can publish them', signed='false')
        else:
            diag.ok(self.STATUS, 'only fault sets signed by the injector are taken',
                    signed='true')

    def take(self, text):
        """Apply the fault set ``text`` to the node's agent; return it, or None (ignored)."""
        log = self.node.get_logger()
        try:
            d = json.loads(text)
            if self.verifier is not None:
                try:
                    d = self.verifier.verify(d)
                except AuthError as exc:
                    self.rejected += 1
                    log.error(f"ignoring a fault set that is not the injector's: {exc}")
                    self.node.diag.error(self.STATUS, f'ignored a forged or replayed fault set: '
                                         f'{exc}', rejected=self.rejected)
                    return None
            f = d['faults']
            self.node.agent.set_faults(f.get('sensor', []), f.get('actuator', []))
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            log.error(f'ignoring malformed fault set: {exc}')
            return None
        log.info(f'fault set #{d.get("seq", 0)}: {len(f.get("sensor", []))} sensor, '
                 f'{len(f.get("actuator", []))} actuator faults')
        return d


class FaultEstimateStatus:
    """
    The 'fault estimate' status of follower ``agent_id`` (``warn``: the threshold).

    Its level and message change (and are logged) when the estimate crosses the threshold; its
    values carry the current largest estimate, refreshed every ``REFRESH_S`` of run time.
    """

    STATUS = 'fault estimate'
    REFRESH_S = 1.0

    def __init__(self, node, agent_id, warn):
        self.node, self.agent_id = node, agent_id
        try:
            self.check = FaultEstimateCheck(float(warn))
        except ValueError as exc:
            raise RunError(f'parameter {exc}') from None
        self._status = ('ok', f'fault estimates below fault_estimate_warn = '
                        f'{self.check.threshold:g}', {})
        self._refreshed = -math.inf   # run time [s] of the last refresh

    def announce(self, diag):
        """Set the status before the run: OK, estimates below the threshold."""
        level, msg, values = self._status
        diag.set(level, self.STATUS, msg, **values)

    def update(self, k, t, estimates):
        """Judge step ``k``'s estimates (at ``t`` s): set and log a change, else refresh."""
        change = self.check.update(estimates)
        if change is None:
            if self.check.current is not None and t - self._refreshed >= self.REFRESH_S:
                self._set(k, t, *self._status)
            return
        large, label, norm = change
        chk, log = self.check, self.node.get_logger()
        values = {'estimate': label, 'norm': f'{norm:.6g}', 'step': k,
                  'fault_estimate_warn': f'{chk.threshold:g}'}
        if large:
            msg = (f'large fault estimate: |{label}| = {norm:.3f} at t = {t:.2f} s, above '
                   f'fault_estimate_warn = {chk.threshold:g}')
            log.warning(f'follower {self.agent_id}: {msg}')
        else:
            msg = (f'fault estimates small again: largest |{label}| = {norm:.3f} at t = '
                   f'{t:.2f} s, below {chk.clear:g}')
            log.info(f'follower {self.agent_id}: {msg}')
        self._status = ('warn' if large else 'ok', msg, values)
        self._set(k, t, *self._status)

    def _set(self, k, t, level, msg, values):
        """Set the status with the current largest estimate among its values."""
        label, norm = self.check.current
        self._refreshed = t
        self.node.diag.set(level, self.STATUS, msg, **values, current_estimate=label,
                           current_norm=f'{norm:.6g}', current_step=k)
