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
The run options: one table for the node parameters, the composer, the launch arguments and CLIs.

Every run node (leader, followers, monitor) declares each option as a read-only parameter
(:func:`resilient_mas_ros.nodes.run_params.declare_run_parameters`); the team's composer
(:func:`resilient_mas_ros.launch_specs.specs`) converts each given value to the parameter's
type; the launch files declare the ones marked ``launch`` as arguments ('' = not given);
:func:`add_run_options` gives ``run_scenario.sh`` (those marked ``run_scenario``) and the
per-agent scripts (all of them, :mod:`resilient_mas_ros.cli.agent`) their ``--flag`` with its
value check and help. The scenario itself is the one more run parameter (a path, or a name in
config/). No ROS here.
"""
import argparse
import math
from typing import Any, Callable, NamedTuple, Union

from .core.scenario import RUN_MODES
from .core.telemetry import DEFAULT_RATE


def _checked(kind, text, ok, what):
    """Return ``kind(text)`` when ``ok`` of it, else raise ValueError('must be <what>, ...')."""
    try:
        v = kind(text)
    except ValueError:
        v = None
    if v is None or not ok(v):
        raise ValueError(f'must be {what}, got {text!r}')
    return v


def positive(text):
    """Return ``text`` as a finite number > 0 (``--rate abc``, ``0``, ``inf`` are refused)."""
    return _checked(float, text, lambda v: v > 0 and math.isfinite(v), 'a positive number')


def count(text):
    """Return ``text`` as a non-negative integer (``--seed 1.5`` is refused)."""
    return _checked(int, text, lambda v: v >= 0, 'a non-negative integer')


def non_negative(text):
    """Return ``text`` as a finite number >= 0."""
    return _checked(float, text, lambda v: v >= 0 and math.isfinite(v), 'a number >= 0')


def priority(text):
    """Return ``text`` as a SCHED_FIFO priority 1-99, or 0: the normal scheduler."""
    return _checked(int, text, lambda v: 0 <= v <= 99, '0 (the normal scheduler) or 1-99')


def latency(text):
    """Return ``text`` as microseconds >= 0, or -1: the kernel chooses."""
    return _checked(int, text, lambda v: v >= -1, '-1 (the kernel chooses) or >= 0 us')


def protocol_name(text):
    """Return ``text`` if it names a registered protocol."""
    from .core.protocols import PROTOCOLS
    if text not in PROTOCOLS:
        raise ValueError(f'must be one of {", ".join(PROTOCOLS)}, got {text!r}')
    return text


class RunOption(NamedTuple):
    """One run option: its names, type, node default, value check and the one text of it."""

    name: str         # composer key and launch argument (command lines: --name-with-dashes)
    param: str        # node parameter
    kind: type        # int, float or str
    default: Any      # the node parameter's default (the scenario's value where it overrides)
    text: str         # what it is: node parameter, launch argument and --help
    unset: str = ''   # the values that mean "not given: the scenario's", if any
    check: Union[Callable, tuple] = str   # a command line's value: a check, or the choices
    metavar: str = ''
    launch: bool = True        # a launch argument of the launch files
    run_scenario: bool = True  # an option of run_scenario.sh (every one is a per-agent one)
    limits: tuple = ()         # (lowest, highest) node parameter value: its declared range

    @property
    def flag(self):
        """Return the command-line option: ``--telemetry-rate``."""
        return '--' + self.name.replace('_', '-')

    @property
    def description(self):
        """Return the node parameter's and launch argument's description."""
        return f'{self.text} ({self.unset})' if self.unset else self.text


RUN_OPTIONS = (
    RunOption('mode', 'mode', str, 'lockstep', 'lockstep | realtime', check=RUN_MODES),
    RunOption('protocol', 'protocol', str, '', 'protocol', "'': the scenario's",
              check=protocol_name, metavar='NAME'),
    RunOption('duration', 'duration', float, 0.0, 'run length [s]', "0 or '': the scenario's",
              positive, 'S', limits=(0.0, 1e7)),
    RunOption('seed', 'seed', int, -1, 'initial-state seed', "-1 or '': the scenario's", count,
              'N', limits=(-1, 2**32 - 1)),
    RunOption('rate', 'realtime_rate', float, 0.0, 'realtime step rate [Hz]',
              "0 or '': the scenario's", positive, 'HZ', limits=(0.0, 1e6)),
    RunOption('dt', 'dt', float, 0.0, 'lockstep step [s]', "0: the scenario's", positive, 'S',
              launch=False, run_scenario=False, limits=(0.0, 10.0)),
    RunOption('telemetry_rate', 'telemetry_rate', float, DEFAULT_RATE,
              'Hz of the telemetry topics, a divisor of the step rate (0: every step)',
              check=non_negative, metavar='HZ', limits=(0.0, 1e6)),
    RunOption('start_timeout', 'start_timeout', float, 60.0,
              'seconds to wait for all agents before failing', check=positive, metavar='S',
              launch=False, run_scenario=False, limits=(1e-3, 1e6)),
    RunOption('step_timeout', 'step_timeout', float, 20.0,
              'lockstep: seconds to wait for a peer before failing', check=positive,
              metavar='S', launch=False, run_scenario=False, limits=(1e-3, 1e6)),
    RunOption('sched_priority', 'sched_priority', int, 0,
              'realtime: SCHED_FIFO priority 1-99 of the executor threads while the run goes on '
              '(0: the normal scheduler); needs root or ulimit -r', check=priority, metavar='P',
              launch=False, limits=(0, 99)),
    RunOption('cpu_dma_latency', 'cpu_dma_latency', int, -1,
              'us: while the node runs, no CPU idles in a state slower to leave than this '
              '(/dev/cpu_dma_latency, as cyclictest holds it; 0: the CPUs poll instead of '
              'sleeping); -1: the kernel chooses; needs root', check=latency, metavar='US',
              launch=False, limits=(-1, 2**31 - 1)),
)


def arg_type(check):
    """Return an ``argparse`` type of a value check (its message becomes argparse's error)."""
    def parse(text):
        try:
            return check(text)
        except ValueError as e:
            raise argparse.ArgumentTypeError(str(e)) from None
    parse.__name__ = check.__name__
    return parse


def add_run_options(parser, front='agent'):
    """
    Add the run options of a front end to an ``argparse`` parser.

    ``front``: 'agent' (a per-agent script: every option) or 'run_scenario'. Not given = None
    (the node's default) except ``--mode`` (lockstep).
    """
    for o in RUN_OPTIONS:
        if front == 'run_scenario' and not o.run_scenario:
            continue
        default = "the scenario's" if o.unset else f'{o.default:g}' \
            if not isinstance(o.default, str) else o.default
        kw = {'metavar': o.metavar or None, 'help': f'{o.text} (default: {default})'}
        if isinstance(o.check, tuple):
            kw.update(choices=o.check, default=o.default, metavar=None)
        elif o.check is protocol_name:   # the registry's names, listed by --help
            from .core.protocols import PROTOCOLS
            kw.update(choices=PROTOCOLS, metavar=None)
        else:
            kw.update(type=arg_type(o.check))
        parser.add_argument(o.flag, dest=o.name, **kw)
    return parser
