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
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import InvalidParameterValueException

from ..core.errors import ResilientMasError
from ..core.scenario import load_scenario, RUN_MODES
from ..core.telemetry import telemetry_every
from ..run_options import RUN_OPTIONS


class RunError(ResilientMasError, RuntimeError):
    """A run cannot go on (timeout, missing peer, protocol mismatch); message says why."""


def descriptor(description, kind, limits=()):
    """Return a read-only ParameterDescriptor, with the range ``limits`` (lowest, highest)."""
    d = ParameterDescriptor(description=description, read_only=True)
    if limits and kind is int:
        d.integer_range = [IntegerRange(from_value=limits[0], to_value=limits[1], step=1)]
    elif limits:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(limits[0]), to_value=float(limits[1]), step=0.0)]
    return d


def declare_described(node, name, default, description, limits=()):
    """
    Declare one read-only parameter with its description and range; return its value.

    A value out of the range is a RunError naming the parameter, its meaning and the range.
    """
    kind = type(default)
    try:
        node.declare_parameter(name, default, descriptor(description, kind, limits))
    except InvalidParameterValueException as exc:
        lo, hi = (str(x) if kind is int else f'{x:g}' for x in limits)
        raise RunError(f'parameter "{name}" ({description}) must be within [{lo}, {hi}]: '
                       f'{exc}') from None
    return node.get_parameter(name).value


def declare_node_parameters(node, table):
    """Declare each ``(name, default, description[, limits])`` of ``table``; return the values."""
    return {row[0]: declare_described(node, *row) for row in table}


def declare_run_parameters(node):
    """
    Declare the parameters every run node has; returns them as a dict.

    ``scenario`` (path or name) and the run options of
    :data:`~resilient_mas_ros.run_options.RUN_OPTIONS`, read-only, each with its description
    and (numbers) its range: a value out of range is a RunError naming the parameter.
    """
    p = {'scenario': declare_described(node, 'scenario', '',
                                       'scenario YAML path or name in config/')}
    for o in RUN_OPTIONS:   # the one table of run options
        p[o.param] = declare_described(node, o.param, o.default, o.description, o.limits)
    if not p['scenario']:
        raise RunError('parameter "scenario" is required (a YAML path or a name in config/)')
    if p['mode'] not in RUN_MODES:
        raise RunError(f'parameter "mode" must be one of {RUN_MODES}, got {p["mode"]!r}')
    return p


def run_telemetry_every(p, step_ns):
    """Return the steps between telemetry samples from ``telemetry_rate`` (RunError if bad)."""
    try:
        return telemetry_every(step_ns, float(p['telemetry_rate']))
    except ValueError as exc:
        raise RunError(f'parameter {exc}') from None


def lock_parameters(node, settable=()):
    """After all declarations: refuse any change while the run goes on, but of ``settable``."""
    allowed = {'use_sim_time', *settable}

    def reject_runtime_changes(params):
        names = [p.name for p in params if p.name not in allowed]
        if names:
            return SetParametersResult(successful=False,
                                       reason=f'{names} cannot change during a run')
        return SetParametersResult(successful=True)
    node.add_on_set_parameters_callback(reject_runtime_changes)


def load_run_scenario(p):
    """Return the scenario with the node's overrides applied (identical in every process)."""
    sc = load_scenario(p['scenario'])
    return sc.with_overrides(protocol=p['protocol'] or None,
                             duration=p['duration'] if p['duration'] > 0 else None,
                             seed=p['seed'] if p['seed'] >= 0 else None,
                             dt=p['dt'] if p['dt'] > 0 else None,
                             realtime_rate=p['realtime_rate'] if p['realtime_rate'] > 0 else None)
