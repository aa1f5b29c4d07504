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
Local leader-follower protocols of follower i (docs/method.md sections 3 and 4).

Every protocol is linear in its own states ``z`` and in the inputs it may use:

    w = [ xbar_i ; nu_i ; x_0 ]       nu_i = sum_j a_ij s_j      (each block shape (n,))

``xbar_i`` is the agent's own corrupted measurement, ``s_j`` the vector in-neighbor j shares
under this protocol, ``x_0`` the leader state (zeros when not pinned, ``g_i = 0``). The classes
write ``z' = Az z + Bw w``, ``u = Cu z + Du w`` and ``s_i = Cs z + Ds w``, name their internal
model ``Am`` and are stepped over ``dt`` by :mod:`.discretization` (default: innovations held,
internal model exact; docs/discretization.md), with the exchange semantics of the distributed
system: at step k every agent publishes ``s_i[k]``, then computes ``u_i[k]`` from the step-k
data it holds (held over the step) and advances to k+1.

Protocol states start at zero (paper section 5).

Every protocol class states its ``name``, what its shared vector means (``shared_meaning``:
neighbors refuse a mismatch), the design gains it needs (``gains``) and the fault estimates it
publishes (``estimates``), and is registered with :func:`register_protocol` in the one registry
(:mod:`.protocol_registry`; its names are offered here too); adding a protocol is a new class
with the decorator (see docs/extending.md).
"""
from __future__ import annotations

from collections.abc import Mapping
from typing import Dict, List, Optional, Tuple, TYPE_CHECKING

import numpy as np

from .discretization import DEFAULT_SCHEME, discretize
from .errors import DesignError, ProtocolInputError
from .lazy import scipy_linalg
from .protocol_registry import (certifiable_protocols, protocol_class, PROTOCOLS,
                                register_protocol, registered_class, SHARED_MEANING, true_signal,
                                TRUTH_SIGNALS, unregister_protocol)

if TYPE_CHECKING:   # annotations only (importing them here would make cycles)
    from .design import Design
    from .graph import Graph
    from .plant import Plant

#: Design gains that exist only when the H-infinity design succeeded (Lemma 1).
HINF_GAINS = ('F1', 'F2', 'P_F2')


def _readonly(a):
    v = a.view()
    v.setflags(write=False)
    return v


#: what this module offers from the registry (its home: :mod:`.protocol_registry`)
__all__ = ['certifiable_protocols', 'HINF_GAINS', 'LinearProtocol', 'make_protocol', 'PROTOCOLS',
           'protocol_class', 'register_protocol', 'registered_class', 'SHARED_MEANING',
           'Standard', 'Theorem1', 'Theorem2', 'Theorem3', 'Theorem4', 'true_signal',
           'TRUTH_SIGNALS', 'unregister_protocol']


class LinearProtocol:
    """
    Base of the five protocols; a subclass fills the continuous-time matrices.

    Parameters
    ----------
    design : Design
        Gains (identical for all agents).
    plant : Plant
    in_weights : dict {int: float}
        ``a_ij`` for each in-neighbor j of this agent (only a_ij > 0).
    pin : float
        ``g_i`` (0 when the agent does not receive the leader).
    dt : float
        Step in seconds.
    scheme : str
        Discretization, one of :data:`.discretization.SCHEMES`.

    """

    #: the protocol's name (scenario files, parameters, ready announcements)
    name: str = ''
    #: what the shared vector s_i is (neighbors must share the same thing)
    shared_meaning: str = ''
    #: the Design attributes the protocol uses (H-infinity ones: see HINF_GAINS)
    gains: Tuple[str, ...] = ('K', 'c')
    #: names of the blocks of z, each of size n; estimates are a subset
    state_blocks: Tuple[str, ...] = ()
    #: block name -> estimate label published for evaluation
    estimates: Dict[str, str] = {}
    #: estimate label -> the true signal it tracks (see :func:`true_signal`: 'delta_s',
    #: 'delta_a', or a matrix, a Design gain or the plant's 'B', times one); reports score it
    #: and plots draw it
    truths: Dict[str, str] = {}
    #: the fault channels on which Lemma 1's H-infinity bound certifies the protocol (what
    #: ``certify`` drives by default: both when two are named); empty: no certificate
    hinf_channels: Tuple[str, ...] = ()

    def __init__(self, design: Design, plant: Plant, in_weights: Mapping[int, float],
                 pin: float, dt: float, scheme: str = DEFAULT_SCHEME) -> None:
        self.n = plant.n
        self.m = plant.m
        self.in_weights = {int(j): float(a) for j, a in in_weights.items() if a > 0}
        self.pin = float(pin)
        self.dt = float(dt)
        self.deg = sum(self.in_weights.values())
        self.check_design(design)
        n = self.n
        Az, Bw, Cu, Du, Cs, Ds = self._continuous(design, plant)
        self.nz = Az.shape[0]
        self.scheme = scheme
        Am = self._internal_model(design, plant)
        self.Am = Az if Am is None else Am
        Phi, Gam = discretize(scheme, Az, Bw, self.Am, plant.A, self.dt)
        # One matrix maps v = [z; w] to [z_next; u]: a single matvec per step.
        self._M = np.block([[Phi, Gam], [Cu, Du]])
        self._S = np.hstack([Cs, Ds[:, :n]])   # s depends on z and xbar only
        self._v = np.zeros(self.nz + 3 * n)
        self._nu = self._v[self.nz + n:self.nz + 2 * n]   # a view: sums land in v directly
        self.z = np.zeros(self.nz)
        self._cont = (Az, Bw, Cu, Du)
        self._est = [(self.estimates[b], slice(k * n, (k + 1) * n))
                     for k, b in enumerate(self.state_blocks) if b in self.estimates]
        self._nbr = tuple(self.in_weights.items())

    @classmethod
    def needs_hinf(cls) -> bool:
        """Return True when the protocol uses the H-infinity gains (F1, F2 or P_F2)."""
        return bool(set(cls.gains) & set(HINF_GAINS))

    @classmethod
    def certify_channel(cls) -> str:
        """Return the channel ``certify`` drives by default: 'sensor', 'actuator' or 'both'."""
        if not cls.hinf_channels:
            raise ValueError(f'protocol {cls.name} has no H-infinity certificate')
        return cls.hinf_channels[0] if len(cls.hinf_channels) == 1 else 'both'

    @classmethod
    def estimate_labels(cls) -> list:
        """Labels of the fault estimates the protocol publishes, in publication order."""
        return [cls.estimates[b] for b in cls.state_blocks if b in cls.estimates]

    @classmethod
    def check_design(cls, design: Design) -> None:
        """Raise DesignError when ``design`` lacks a gain this protocol needs."""
        if cls.needs_hinf():
            design.require_hinf(cls.name)
        missing = [g for g in cls.gains if getattr(design, g, None) is None]
        if missing:
            raise DesignError(f'protocol {cls.name} needs the gains {missing}, which the design '
                              'does not hold')

    # -- to be provided by subclasses -------------------------------------------------------
    def _continuous(self, design, plant):
        raise NotImplementedError

    def _internal_model(self, design: Design, plant: Plant) -> Optional[np.ndarray]:
        """
        Return ``Am``, the part of ``Az`` propagated exactly over a step.

        ``Am``: the part of ``Az`` propagated exactly over a step, the innovations held
        (docs/discretization.md). None (the default): all of ``Az`` is, i.e. the exact ZOH of the
        protocol ODE with its inputs held.
        """
        return None

    # -- public API -------------------------------------------------------------------------
    @property
    def neighbor_ids(self) -> Tuple[int, ...]:
        """In-neighbor ids whose shared vector this protocol needs each step."""
        return tuple(sorted(self.in_weights))

    @property
    def step_matrix(self) -> np.ndarray:
        """
        Return the step matrix ``M`` of ``[z_next; u] = M [z; xbar; nu; x_0]``.

        ``M`` with ``[z_next; u] = M [z; xbar; nu; x_0]`` (read-only view; the batched simulator
        assembles the network from it).
        """
        return _readonly(self._M)

    @property
    def shared_matrix(self) -> np.ndarray:
        """``S`` with ``s = S [z; xbar]``, the shared vector (read-only view)."""
        return _readonly(self._S)

    @property
    def needs_leader(self) -> bool:
        """Return True iff the agent is pinned (g_i > 0)."""
        return self.pin > 0

    def shared(self, xbar: np.ndarray) -> np.ndarray:
        """Return the vector ``s_i`` this agent publishes to its out-neighbors this step."""
        nz = self.nz
        v = self._v
        v[:nz] = self.z
        v[nz:nz + self.n] = xbar
        return self._S @ v[:nz + self.n]

    def step(self, xbar: np.ndarray, neighbors: Mapping[int, np.ndarray],
             leader: Optional[np.ndarray] = None) -> np.ndarray:
        """
        Compute ``u_i[k]`` and advance the protocol states to step k+1.

        Parameters
        ----------
        xbar : array, shape (n,)
            Own corrupted measurement at step k.
        neighbors : mapping {int: array (n,)}
            Shared vectors ``s_j[k]`` of exactly the in-neighbors.
        leader : array (n,) or None
            ``x_0[k]``; required iff pinned.

        Returns
        -------
        u : ndarray, shape (m,)

        """
        n, nz = self.n, self.nz
        v = self._v
        v[:nz] = self.z
        v[nz:nz + n] = xbar
        nu = self._nu
        nu[:] = 0.0
        try:
            for j, a in self._nbr:
                nu += a * neighbors[j]
        except KeyError as exc:
            raise ProtocolInputError(f'{self.name}: missing shared vector of in-neighbor '
                                     f'{exc.args[0]}') from None
        except ValueError:
            raise ProtocolInputError(f'{self.name}: neighbor vectors must have shape ({n},)') \
                from None
        if self.pin > 0:
            if leader is None:
                raise ProtocolInputError(f'{self.name}: pinned agent needs the leader state')
            v[nz + 2 * n:] = leader
        out = self._M @ v
        self.z = out[:nz]
        return out[nz:]

    def estimate(self) -> Dict[str, np.ndarray]:
        """
        Return current fault estimates, ``{label: ndarray (n,)}``.

        Empty for the standard one.
        """
        return {label: self.z[s].copy() for label, s in self._est}

    @property
    def estimate_layout(self) -> List[Tuple[str, slice]]:
        """``[(label, slice of z)]`` of the fault estimates, in publication order."""
        return list(self._est)

    def rhs(self, z: np.ndarray, w: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Continuous-time right-hand side ``(z', u)`` for analysis and tests."""
        Az, Bw, Cu, Du = self._cont
        return Az @ z + Bw @ w, Cu @ z + Du @ w

    def _blocks(self):
        """``n``, identity and zero blocks (n, n), ``g_i`` and ``d_i + g_i``."""
        n = self.n
        return n, np.eye(n), np.zeros((n, n)), self.pin, self.deg + self.pin


@register_protocol
class Standard(LinearProtocol):
    """Eq. (5): ``u_i = c K (sum_j a_ij (xbar_j - xbar_i) + g_i (x_0 - xbar_i))``; shares xbar."""

    name = 'standard'
    shared_meaning = 'measurement'        # xbar_i

    def _continuous(self, design, plant):
        n, I, Z, g, dg = self._blocks()
        cK = design.c * design.K
        Du = cK @ np.hstack([-dg * I, I, g * I])
        return (np.zeros((0, 0)), np.zeros((0, 3 * n)), np.zeros((self.m, 0)), Du,
                np.zeros((n, 0)), np.hstack([I, Z, Z]))


@register_protocol
class Theorem1(LinearProtocol):
    """
    Eqs. (6)-(9), adaptive, sensor faults; z = [xhat, r, dhat_s]; shares r.

    ``xtilde = xbar - r``;
    ``xhat' = F (xtilde - xhat) + (A - BK) xhat - dhat_s``;
    ``r' = A r + c F_o (sum_j a_ij (r_j - r) + g (x_0 - r))``;
    ``dhat_s' = P_s4 xhat + P_s2^T xtilde - a_s dhat_s``;  ``u = -K xhat``.
    """

    name = 'theorem1'
    shared_meaning = 'leader_observer'    # r_i
    gains = ('K', 'c', 'F_o', 'P_s', 'a_s')
    state_blocks = ('xhat', 'r', 'dhat_s')
    estimates = {'dhat_s': 'd_s_hat'}
    truths = {'d_s_hat': 'F_o delta_s'}

    def _continuous(self, design, plant):
        n, I, Z, g, dg = self._blocks()
        A, B, K, F, c = plant.A, plant.B, design.K, design.F_o, design.c
        _, Ps2, Ps4 = design.blocks_ps()
        cF = c * design.F_o
        Az = np.block([[A - B @ K - F, -F, -I],
                       [Z, A - dg * cF, Z],
                       [Ps4, -Ps2.T, -design.a_s * I]])
        Bw = np.block([[F, Z, Z],
                       [Z, cF, g * cF],
                       [Ps2.T, Z, Z]])
        Cu = np.hstack([-K, np.zeros((self.m, 2 * n))])
        Du = np.zeros((self.m, 3 * n))
        Cs = np.hstack([Z, I, Z])
        return Az, Bw, Cu, Du, Cs, np.zeros((n, 3 * n))

    def _internal_model(self, design: Design, plant: Plant) -> np.ndarray:
        # xhat models x_i - x_0 (input -BK xhat = B u held, as the plant holds u), r models
        # x_0; dhat_s leaks at a_s.
        return scipy_linalg().block_diag(plant.A, plant.A, -design.a_s * np.eye(self.n))


@register_protocol
class Theorem2(LinearProtocol):
    """
    Eqs. (23)-(27), H-infinity, sensor faults; z = [xhat, delta_hat]; shares xhat.

    ``ehat = sum_j a_ij (xhat_j - xhat) + g (x_0 - xhat)``; ``e = xbar - xhat - delta_hat``;
    ``u = c K ehat``; ``xhat' = A xhat + c B K ehat + (F1 + F2) e``; ``delta_hat' = -F1 e``.
    """

    name = 'theorem2'
    shared_meaning = 'state_observer'     # xhat_i
    gains: Tuple[str, ...] = ('K', 'c', 'F1', 'F2')
    state_blocks: Tuple[str, ...] = ('xhat', 'delta_hat')
    estimates = {'delta_hat': 'delta_s_hat'}
    truths = {'delta_s_hat': 'delta_s'}
    hinf_channels: Tuple[str, ...] = ('sensor',)

    def _hinf_parts(self, design, plant):
        n, I, Z, g, dg = self._blocks()
        A, B = plant.A, plant.B
        cK = design.c * design.K
        F1, F2 = design.F1, design.F2
        # ehat = -dg xhat + nu + g x0 ; e = xbar - xhat - delta_hat
        Az = np.block([[A - dg * (B @ cK) - (F1 + F2), -(F1 + F2)],
                       [F1, F1]])
        Bw = np.block([[F1 + F2, B @ cK, g * (B @ cK)],
                       [-F1, Z, Z]])
        Cu = np.hstack([-dg * cK, np.zeros((self.m, n))])
        Du = np.hstack([np.zeros((self.m, n)), cK, g * cK])
        Cs = np.hstack([I, Z])
        return Az, Bw, Cu, Du, Cs, np.zeros((n, 3 * n))

    def _continuous(self, design, plant):
        return self._hinf_parts(design, plant)

    def _internal_model(self, design: Design, plant: Plant) -> np.ndarray:
        # xhat models x_i (input c B K ehat = B u held); delta_hat is a pure integrator.
        return scipy_linalg().block_diag(plant.A, np.zeros((self.n, self.n)))


@register_protocol
class Theorem3(Theorem2):
    """
    Eqs. (31)-(36), adaptive, sensor + actuator faults; z = [xhat, delta_hat, dhat_a].

    As Theorem 2 with ``xhat' += dhat_a`` and
    ``dhat_a' = P_F21 e - P_F23^T delta_hat - a_d dhat_a``.
    """

    name = 'theorem3'
    gains: Tuple[str, ...] = ('K', 'c', 'F1', 'F2', 'P_F2', 'a_d')
    state_blocks: Tuple[str, ...] = ('xhat', 'delta_hat', 'dhat_a')
    estimates = {'delta_hat': 'delta_s_hat', 'dhat_a': 'd_a_hat'}
    truths = {'delta_s_hat': 'delta_s', 'd_a_hat': 'B delta_a'}
    hinf_channels: Tuple[str, ...] = ()       # adaptive: Lemma 1's bound does not cover it

    def _continuous(self, design, plant):
        Az2, Bw2, Cu2, Du2, Cs2, Ds2 = self._hinf_parts(design, plant)
        n = self.n
        I, Z = np.eye(n), np.zeros((n, n))
        PF21, _, PF23, _ = design.blocks_pf2()
        # dhat_a' = PF21 (xbar - xhat - delta_hat) - PF23^T delta_hat - a_d dhat_a
        Az = np.block([[Az2, np.vstack([I, Z])],
                       [-PF21, -PF21 - PF23.T, -design.a_d * I]])
        Bw = np.vstack([Bw2, np.hstack([PF21, Z, Z])])
        Cu = np.hstack([Cu2, np.zeros((self.m, n))])
        Cs = np.hstack([Cs2, Z])
        return Az, Bw, Cu, Du2, Cs, Ds2

    def _internal_model(self, design: Design, plant: Plant) -> np.ndarray:
        # dhat_a (the estimate of B delta_a) enters xhat held, as the plant holds delta_a[k];
        # it leaks at a_d.
        return scipy_linalg().block_diag(plant.A, np.zeros((self.n, self.n)),
                                         -design.a_d * np.eye(self.n))


@register_protocol
class Theorem4(Theorem2):
    """Eqs. (38)-(42): the Theorem 2 protocol, actuator fault treated as a disturbance."""

    name = 'theorem4'
    hinf_channels: Tuple[str, ...] = ('sensor', 'actuator')


def make_protocol(name: str, design: Design, plant: Plant, graph: Graph, agent_id: int,
                  dt: float, scheme: str = DEFAULT_SCHEME) -> LinearProtocol:
    """Build the protocol object of follower ``agent_id`` from the graph's local view."""
    return protocol_class(name)(design, plant, graph.in_neighbors(agent_id),
                                graph.pin(agent_id), dt, scheme)
