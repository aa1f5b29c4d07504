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
Leader and follower agents: plant + faults + protocol of one agent, no communication.

The in-process simulator and the ROS nodes both drive these classes, so the two give the same
numbers. One step k of follower i, at scenario time ``t_k = k dt``:

1. ``measure(k)``: ``xbar_i[k] = x_i[k] + delta_s(t_k)`` (sensor fault);
2. ``shared()``: the vector ``s_i[k]`` it publishes to its out-neighbors;
3. ``advance(k, neighbors, leader)``: ``u_i[k]`` from the protocol, ``ubar = u + delta_a(t_k)``
   (actuator fault), plant and protocol states advanced to k+1 (held over the step).
"""
from __future__ import annotations

from typing import Dict, Mapping, Optional, Sequence, Tuple, TYPE_CHECKING

import numpy as np

from .faults import FaultChannel, make_fault
from .plant import DiscretePlant
from .protocols import make_protocol

if TYPE_CHECKING:   # annotations only (importing them here would make cycles)
    from .design import Design
    from .scenario import Scenario


class LeaderAgent:
    """Unforced command generator ``x_0' = A x_0``, advanced by the exact discretization."""

    def __init__(self, scenario: Scenario, dt: Optional[float] = None) -> None:
        self.dt = float(dt or scenario.dt)
        self._plant = DiscretePlant(scenario.plant, self.dt, scenario.leader_x0)
        self._zero = np.zeros(scenario.plant.m)

    @property
    def x(self) -> np.ndarray:
        """Return the current leader state (n,)."""
        return self._plant.x

    @property
    def step_matrix(self) -> np.ndarray:
        """``[Phi, Gamma]`` of the leader's exact step (Gamma unused: no input), read-only."""
        return self._plant.step_matrix

    def advance(self) -> np.ndarray:
        """Advance one step; returns the new leader state (n,)."""
        return self._plant.step(self._zero)


class FollowerAgent:
    """Follower ``agent_id``: its plant, its own sensor/actuator faults and its protocol."""

    def __init__(self, scenario: Scenario, design: Design, agent_id: int,
                 protocol: Optional[str] = None, dt: Optional[float] = None) -> None:
        self.agent_id = int(agent_id)
        self.dt = float(dt or scenario.dt)
        self.protocol_name = protocol or scenario.protocol
        p = scenario.plant
        self.plant = DiscretePlant(p, self.dt, scenario.followers_x0[self.agent_id - 1])
        self.protocol = make_protocol(self.protocol_name, design, p, scenario.graph,
                                      self.agent_id, self.dt, scenario.discretization)
        self.sensor = FaultChannel(p.n, [make_fault(s, p.n)
                                         for s in scenario.faults_for(self.agent_id, 'sensor')])
        self.actuator = FaultChannel(p.m, [make_fault(s, p.m)
                                           for s in scenario.faults_for(self.agent_id,
                                                                        'actuator')])
        self.xbar = np.zeros(p.n)      # measured at each step before it is used
        self.delta_s = np.zeros(p.n)

    def set_faults(self, sensor: Sequence[dict], actuator: Sequence[dict]) -> None:
        """
        Hold exactly these fault specs (dicts as ``Fault.to_dict``) on the two channels.

        Every spec goes through :func:`make_fault` once; both channels are validated before
        either changes (a bad set raises FaultSpecError and leaves the faults as they were).
        """
        s = [make_fault(spec, self.sensor.dim) for spec in sensor]
        a = [make_fault(spec, self.actuator.dim) for spec in actuator]
        self.sensor.replace_faults(s)
        self.actuator.replace_faults(a)

    def time(self, k: int) -> float:
        """Scenario time of step k (computed, never accumulated: identical in every process)."""
        return k * self.dt

    def measure(self, k: int) -> np.ndarray:
        """Corrupted measurement at step k (n,)."""
        self.xbar, self.delta_s = self.sensor.apply(self.time(k), self.plant.x)
        return self.xbar

    def shared(self) -> np.ndarray:
        """Return the protocol's shared vector at the current step (n,)."""
        return self.protocol.shared(self.xbar)

    def estimates(self) -> Dict[str, np.ndarray]:
        """
        Return the protocol's fault estimates now, ``{label: slice of z}`` (empty: none).

        The labels and order of the protocol's ``estimate_layout``; the arrays are views of its
        state (copy them to keep them).
        """
        z = self.protocol.z
        return {label: z[sl] for label, sl in self.protocol.estimate_layout}

    def advance(self, k: int, neighbors: Mapping[int, np.ndarray],
                leader: Optional[np.ndarray] = None) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply the protocol and faults at step k; returns ``(u, ubar, delta_a)``."""
        u = self.protocol.step(self.xbar, neighbors, leader if self.protocol.needs_leader
                               else None)
        ubar, delta_a = self.actuator.apply(self.time(k), u)
        self.plant.step(ubar)
        return u, ubar, delta_a
