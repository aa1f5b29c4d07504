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
The run options: one table for the node parameters, the composer and the launch arguments.

Every run node (leader, followers, monitor) declares each option as a read-only parameter
(:func:`resilient_mas_ros.nodes.run_params.declare_run_parameters`); the team's composer
(:func:`resilient_mas_ros.launch_specs.specs`) converts each given value to the parameter's
type; the launch files declare the ones marked ``launch`` as arguments ('' = not given).
The scenario itself is the one more run parameter (a path, or a name in config/). No ROS here.
"""
from typing import Any, NamedTuple

from .core.telemetry import DEFAULT_RATE


class RunOption(NamedTuple):
    """One run option: its names, type, node default and the one description of it."""

    name: str         # composer key and launch argument (run_scenario.sh: --name-with-dashes)
    param: str        # node parameter
    kind: type        # int, float or str
    default: Any      # the node parameter's default (the scenario's value where it overrides)
    text: str         # the one description: node parameter, launch argument
    launch: bool = True   # a launch argument of the launch files


RUN_OPTIONS = (
    RunOption('mode', 'mode', str, 'lockstep', 'lockstep | realtime'),
    RunOption('protocol', 'protocol', str, '', "protocol override ('' = the scenario's)"),
    RunOption('duration', 'duration', float, 0.0,
              "run length override [s] (<= 0 or '': the scenario's)"),
    RunOption('seed', 'seed', int, -1, "initial-state seed override (-1 or '': the scenario's)"),
    RunOption('rate', 'realtime_rate', float, 0.0,
              "realtime step rate override [Hz] (<= 0 or '': the scenario's)"),
    RunOption('dt', 'dt', float, 0.0, "lockstep step override [s] (<= 0: the scenario's)",
              launch=False),
    RunOption('telemetry_rate', 'telemetry_rate', float, DEFAULT_RATE,
              'Hz of the telemetry topics, a divisor of the step rate (<= 0: every step)'),
    RunOption('start_timeout', 'start_timeout', float, 60.0,
              'seconds to wait for all agents before failing', launch=False),
    RunOption('step_timeout', 'step_timeout', float, 20.0,
              'lockstep: seconds to wait for a peer before failing', launch=False),
    RunOption('sched_priority', 'sched_priority', int, 0,
              'realtime: SCHED_FIFO priority 1-99 of the executor threads while the run goes on '
              '(0: the normal scheduler); needs root or ulimit -r', launch=False),
    RunOption('cpu_dma_latency', 'cpu_dma_latency', int, -1,
              'us: while the node runs, no CPU idles in a state slower to leave than this '
              '(/dev/cpu_dma_latency, as cyclictest holds it; 0: the CPUs poll instead of '
              'sleeping); -1: the kernel chooses; needs root', launch=False),
)
