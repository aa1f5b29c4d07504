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
The parameters every run node declares, and the scenario they select.

Run options as node parameters (read-only while the run goes on), their checks
(:class:`RunError`), the telemetry rate and the scenario with the overrides applied
(identical in every process of a run).
"""
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

from ..core.errors import ResilientMasError
from ..core.scenario import load_scenario, RUN_MODES
from ..core.telemetry import telemetry_every
from ..run_options import RUN_OPTIONS


class RunError(ResilientMasError, RuntimeError):
    """A run cannot go on (timeout, missing peer, protocol mismatch); message says why."""


def declare_run_parameters(node):
    """
    Declare the parameters every run node has; returns them as a dict.

    ``scenario`` (path or name), ``mode`` (lockstep|realtime), ``protocol`` ('' = scenario's),
    ``duration`` (<= 0: scenario's), ``seed`` (-1: scenario's), ``realtime_rate`` [Hz] and
    ``dt`` [s] (<= 0: scenario's), ``telemetry_rate`` [Hz] (see core.telemetry),
    ``start_timeout`` [s],
    ``step_timeout`` [s] (lockstep: longest wait for a peer's step data).
    """
    ro = ParameterDescriptor(read_only=True)
    specs = [('scenario', '', 'scenario YAML path or name in config/')] + \
        [(o.param, o.default, o.description) for o in RUN_OPTIONS]   # the one table of run options
    for name, default, desc in specs:
        node.declare_parameter(name, default, ParameterDescriptor(
            description=desc, read_only=ro.read_only))
    p = {name: node.get_parameter(name).value for name, _, _ in specs}
    if not p['scenario']:
        raise RunError('parameter "scenario" is required (a YAML path or a name in config/)')
    if p['mode'] not in RUN_MODES:
        raise RunError(f'parameter "mode" must be one of {RUN_MODES}, got {p["mode"]!r}')
    for k in ('start_timeout', 'step_timeout'):
        if not p[k] > 0:
            raise RunError(f'parameter "{k}" must be > 0, got {p[k]}')
    if not 0 <= p['sched_priority'] <= 99:
        raise RunError('parameter "sched_priority" must be 0 (the normal scheduler) or a '
                       f'SCHED_FIFO priority 1-99, got {p["sched_priority"]}')
    if p['cpu_dma_latency'] < -1:
        raise RunError('parameter "cpu_dma_latency" must be -1 (the kernel chooses) or a '
                       f'latency >= 0 us, got {p["cpu_dma_latency"]}')
    return p


def run_telemetry_every(p, step_ns):
    """Return the steps between telemetry samples from ``telemetry_rate`` (RunError if bad)."""
    try:
        return telemetry_every(step_ns, float(p['telemetry_rate']))
    except ValueError as exc:
        raise RunError(f'parameter {exc}') from None


def lock_parameters(node):
    """After all declarations: refuse any parameter change while the run goes on."""
    node.add_on_set_parameters_callback(_reject_runtime_changes)


def _reject_runtime_changes(params):
    names = [p.name for p in params if p.name != 'use_sim_time']
    if names:
        return SetParametersResult(successful=False,
                                   reason=f'{names} cannot change during a run')
    return SetParametersResult(successful=True)


def load_run_scenario(p):
    """Return the scenario with the node's overrides applied (identical in every process)."""
    sc = load_scenario(p['scenario'])
    return sc.with_overrides(protocol=p['protocol'] or None,
                             duration=p['duration'] if p['duration'] > 0 else None,
                             seed=p['seed'] if p['seed'] >= 0 else None,
                             dt=p['dt'] if p['dt'] > 0 else None,
                             realtime_rate=p['realtime_rate'] if p['realtime_rate'] > 0 else None)
