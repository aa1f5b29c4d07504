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
Scenario files: one YAML schema for plant, graph, protocol, design, faults, run settings.

:func:`load_scenario` turns a file (or :func:`parse_scenario` a dict) into a validated
:class:`Scenario`; any malformed or inconsistent entry raises one :class:`ScenarioError`
naming the key (e.g. ``graph.adjacency``), never a traceback from deep inside. See
config/paper_theorem3.yaml for a commented example of every key.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
import math
import os
from pathlib import Path
from typing import Any, List, Optional, Union

import numpy as np

from .certificate import HINF_METHODS
from .design import DesignSettings
from .discretization import check_scheme, DEFAULT_SCHEME
from .errors import GraphError, ScenarioError
from .fault_profiles import FAULT_VALUE_LIMIT, FaultSpecError, is_seeded
from .faults import agent_noise_seed, CHANNELS, make_fault, resolve_components
from .graph import generate_graph, GENERATORS, Graph, make_graph, MAX_FOLLOWERS
from .plant import Plant, two_mass_spring
from .protocols import PROTOCOLS
from .scenario_fields import (check_keys, finite_bounded, mapping, matrix,
                              MAX_INITIAL_ABS, number, short, target_agents, vector)
from .yaml_loader import read_yaml_file

PathLike = Union[str, os.PathLike]

# Limits on what a scenario may ask for: beyond them a run would hang or exhaust memory, and no
# study of these protocols needs more. Each error gives the limit and what was asked.
MAX_STEPS = 10_000_000           # 10^4 s at 1 ms; the in-process trajectory is also budgeted
MIN_DT = 1e-6                    # s
MAX_RATE = 10_000.0              # Hz, realtime
MAX_HINF_MAXITER = 100_000     # and design.hinf.time_budget (default 600 s) bounds the time

# Defaults of the design keys: the DesignSettings field defaults (their one home).
_DESIGN_DEFAULTS = {f.name: f.default for f in fields(DesignSettings)}

#: how a distributed run advances: lockstep (deterministic, step dt) or realtime (a timer)
RUN_MODES = ('lockstep', 'realtime')

TOP_KEYS = ('name', 'description', 'plant', 'graph', 'protocol', 'design', 'faults', 'initial',
            'simulation', 'metrics', 'limits')


@dataclass(frozen=True)
class FaultEntry:
    """A scheduled fault: the validated spec dict for one agent and channel."""

    agent: int
    channel: str
    spec: dict


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; arrays are float64."""

    name: str
    description: str
    plant: Plant
    graph: Graph
    protocol: str
    design: DesignSettings
    faults: tuple
    leader_x0: np.ndarray
    followers_x0: np.ndarray        # (N, n)
    seed: int
    dt: float
    duration: float
    realtime_rate: float
    index_components: tuple
    discretization: str = DEFAULT_SCHEME
    fault_value_limit: float = FAULT_VALUE_LIMIT   # limits.fault_value: bound of fault params
    source: str = ''
    raw: Any = field(default=None, repr=False, compare=False)

    @property
    def num_followers(self) -> int:
        """N."""
        return self.graph.num_followers

    @property
    def num_steps(self) -> int:
        """Return the number of fixed steps of size dt in the run."""
        return int(round(self.duration / self.dt))

    def step_ns(self, mode: str, rate: Optional[float] = None) -> int:
        """
        Return the step of a run in integer nanoseconds, the unit every process exchanges.

        ``lockstep``: ``simulation.dt``; ``realtime``: ``1 / rate`` (default
        ``simulation.realtime_rate``) [Hz].
        """
        if mode not in RUN_MODES:
            raise ScenarioError('mode', f'must be one of {RUN_MODES}, got {mode!r}')
        if mode == 'lockstep':
            dt = self.dt
        else:
            rate = self.realtime_rate if rate is None else rate
            if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0 \
                    or not math.isfinite(rate):
                raise ScenarioError('simulation.realtime_rate', f'must be > 0 Hz, got {rate!r}')
            dt = 1.0 / rate
        return int(round(dt * 1e9))

    def run_steps(self, step_ns: int) -> int:
        """Return number of steps of a run with step ``step_ns`` [ns] (samples 0..steps)."""
        return int(round(self.duration * 1e9 / step_ns))

    def with_overrides(self, protocol: Optional[str] = None, duration: Optional[float] = None,
                       seed: Optional[int] = None, dt: Optional[float] = None,
                       realtime_rate: Optional[float] = None) -> 'Scenario':
        """Copy with CLI / parameter overrides applied (and re-validated)."""
        raw = dict(self.raw)
        if protocol is not None:
            raw['protocol'] = protocol
        sim = dict(raw.get('simulation') or {})
        if duration is not None:
            sim['duration'] = duration
        if dt is not None:
            sim['dt'] = dt
        if realtime_rate is not None:
            sim['realtime_rate'] = realtime_rate
        raw['simulation'] = sim
        if seed is not None:
            init = dict(raw.get('initial') or {})
            init['seed'] = seed
            raw['initial'] = init
        return parse_scenario(raw, self.source)

    def faults_for(self, agent: int, channel: str) -> List[dict]:
        """Scheduled fault specs of one agent's channel, in file order."""
        return [f.spec for f in self.faults if f.agent == agent and f.channel == channel]


def _plant(d):
    d = mapping(d, 'plant')
    model = d.get('model', 'two_mass_spring')
    if model == 'two_mass_spring':
        check_keys(d, 'plant', ('model', 'params'))
        params = mapping(d.get('params'), 'plant.params')
        check_keys(params, 'plant.params', ('k1', 'k2', 'm1', 'm2'))
        for k, v in params.items():
            number(v, f'plant.params.{k}', positive=True)
        return two_mass_spring(**params)
    if model == 'linear':
        check_keys(d, 'plant', ('model', 'A', 'B', 'state_names', 'input_names'))
        for k in ('A', 'B'):
            if k not in d:
                raise ScenarioError(f'plant.{k}', 'is required for model: linear')
        try:
            A = np.array(d['A'], dtype=float)
            B = np.array(d['B'], dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise ScenarioError('plant', 'A and B must be numeric matrices') from None
        finite_bounded(A, 'plant.A')
        finite_bounded(B, 'plant.B')
        if A.ndim == 2 and B.ndim == 2 and B.shape[1] == 0:
            raise ScenarioError('plant.B', 'needs at least one input column')
        names = {}
        for k in ('state_names', 'input_names'):
            v = d.get(k)
            if v is not None and (not isinstance(v, list)
                                  or not all(isinstance(x, str) and x for x in v)):
                raise ScenarioError(f'plant.{k}', f'must be a list of non-empty names, got {v!r}')
            names[k] = tuple(v or ())
        return Plant(A, B, names['state_names'], names['input_names'])
    raise ScenarioError('plant.model', f"must be 'two_mass_spring' or 'linear', got {model!r}")


GENERATE_KEYS = ('generate', 'followers', 'seed', 'pinned', 'weights', 'pin_weight',
                 'extra_edges', 'p', 'bidirectional', 'columns')


def _graph(d):
    d = mapping(d, 'graph')
    if 'generate' in d:
        check_keys(d, 'graph', GENERATE_KEYS)
        if d['generate'] not in GENERATORS:
            raise ScenarioError('graph.generate',
                                f'must be one of {list(GENERATORS)}, got {d["generate"]!r}')
        if 'followers' not in d:
            raise ScenarioError('graph.followers', 'is required with graph.generate')
        kw = {k: d[k] for k in GENERATE_KEYS[2:] if k in d}
        try:
            g = generate_graph(d['generate'], d['followers'], **kw)
        except GraphError as exc:
            raise ScenarioError('graph', str(exc)) from None
        finite_bounded(g.adjacency, 'graph.weights')
        finite_bounded(g.pinning, 'graph.pin_weight')
        return g
    check_keys(d, 'graph', ('adjacency', 'pinning'))
    for k in ('adjacency', 'pinning'):
        if k not in d:
            raise ScenarioError(f'graph.{k}', 'is required')
    for k in ('adjacency', 'pinning'):
        if isinstance(d[k], list) and len(d[k]) > MAX_FOLLOWERS:
            raise ScenarioError(f'graph.{k}', f'has {len(d[k])} rows; at most {MAX_FOLLOWERS} '
                                'followers are supported')
    try:
        g = make_graph(d['adjacency'], d['pinning'])
    except GraphError as exc:
        raise ScenarioError('graph', str(exc)) from None
    except OverflowError:
        raise ScenarioError('graph', 'weights must be finite numbers') from None
    finite_bounded(g.adjacency, 'graph.adjacency')
    finite_bounded(g.pinning, 'graph.pinning')
    return g


def _design(d, n, m):
    d = mapping(d, 'design')
    keys = ('Q', 'R', 'Q_o', 'R_o', 'Q_s', 'Q_F2', 'c', 'allow_low_coupling', 'a_s', 'a_d',
            'hinf', 'gains_file')
    check_keys(d, 'design', keys)
    h = mapping(d.get('hinf'), 'design.hinf')
    check_keys(h, 'design.hinf', ('method', 'omega', 'zeta', 'Qbar', 'Rbar', 'gamma', 'start',
                                  'maxiter', 'time_budget'))
    method = h.get('method', _DESIGN_DEFAULTS['hinf_method'])
    if method not in HINF_METHODS:
        raise ScenarioError('design.hinf.method', f'must be one of {HINF_METHODS}, got {method!r}')
    start = h.get('start', _DESIGN_DEFAULTS['hinf_start'])
    if start not in ('pole_placement', 'zero'):
        raise ScenarioError('design.hinf.start',
                            f"must be 'pole_placement' or 'zero', got {start!r}")
    maxiter = h.get('maxiter', _DESIGN_DEFAULTS['hinf_maxiter'])
    if isinstance(maxiter, bool) or not isinstance(maxiter, int) or maxiter < 1:
        raise ScenarioError('design.hinf.maxiter',
                            f'must be a positive integer, got {short(maxiter)}')
    if maxiter > MAX_HINF_MAXITER:
        raise ScenarioError('design.hinf.maxiter',
                            f'must be at most {MAX_HINF_MAXITER}, got {maxiter}')
    alc = d.get('allow_low_coupling', _DESIGN_DEFAULTS['allow_low_coupling'])
    if not isinstance(alc, bool):
        raise ScenarioError('design.allow_low_coupling', f'must be true or false, got {alc!r}')
    gamma = h.get('gamma')
    gains_file = d.get('gains_file')
    if gains_file is not None and not isinstance(gains_file, str):
        raise ScenarioError('design.gains_file', 'must be a path string')
    return DesignSettings(
        Q=matrix(d.get('Q'), 'design.Q', (n, n), spd=True),
        R=matrix(d.get('R'), 'design.R', (m, m), spd=True),
        Q_o=matrix(d.get('Q_o'), 'design.Q_o', (n, n), spd=True),
        R_o=matrix(d.get('R_o'), 'design.R_o', (n, n), spd=True),
        Q_s=matrix(d.get('Q_s'), 'design.Q_s', (2 * n, 2 * n), spd=True),
        Q_F2=matrix(d.get('Q_F2'), 'design.Q_F2', (2 * n, 2 * n), spd=True),
        Qbar=matrix(h.get('Qbar'), 'design.hinf.Qbar', (2 * n, 2 * n), spd=True),
        Rbar=matrix(h.get('Rbar'), 'design.hinf.Rbar', (2 * n, 2 * n), spd=True),
        c=number(d.get('c', _DESIGN_DEFAULTS['c']), 'design.c', positive=True),
        allow_low_coupling=alc,
        a_s=number(d.get('a_s', _DESIGN_DEFAULTS['a_s']), 'design.a_s', positive=True),
        a_d=number(d.get('a_d', _DESIGN_DEFAULTS['a_d']), 'design.a_d', positive=True),
        hinf_method=method,
        hinf_omega=number(h.get('omega', _DESIGN_DEFAULTS['hinf_omega']), 'design.hinf.omega',
                          positive=True),
        hinf_zeta=number(h.get('zeta', _DESIGN_DEFAULTS['hinf_zeta']), 'design.hinf.zeta',
                         positive=True),
        hinf_gamma=None if gamma is None else number(gamma, 'design.hinf.gamma', positive=True),
        hinf_start=start,
        hinf_maxiter=maxiter,
        hinf_time_budget=number(h.get('time_budget', _DESIGN_DEFAULTS['hinf_time_budget']),
                                'design.hinf.time_budget', positive=True),
        gains_file=gains_file,
    )


def _components(v, key, names):
    """Map names or 0-based indices to indices (``'all'`` and None stay ``'all'``)."""
    try:
        return resolve_components(v, names, none_is_all=True)
    except FaultSpecError as exc:
        raise ScenarioError(key, str(exc)) from None


def _faults(lst, plant, N, value_limit=None):
    if lst is None:
        return ()
    if not isinstance(lst, list):
        raise ScenarioError('faults', 'must be a list of fault entries')
    out = []
    for k, e in enumerate(lst):
        key = f'faults[{k}]'
        e = mapping(e, key)
        e = dict(e)
        agents = target_agents(e.pop('agents', 'all'), f'{key}.agents', N)
        shared = e.pop('shared', False)
        if not isinstance(shared, bool):
            raise ScenarioError(f'{key}.shared', f'must be true or false, got {shared!r}')
        if shared and not is_seeded(e.get('profile')):
            raise ScenarioError(f'{key}.shared', 'only a random fault (noise) has a stream to '
                                'share')
        channel = e.pop('channel', None)
        if channel not in CHANNELS:
            raise ScenarioError(f'{key}.channel', f'must be one of {CHANNELS}, got {channel!r}')
        names = plant.state_names if channel == 'sensor' else plant.input_names
        dim = plant.n if channel == 'sensor' else plant.m
        e['components'] = _components(e.get('components'), f'{key}.components', names)
        try:
            f = make_fault(e, dim, value_limit=value_limit)
        except FaultSpecError as exc:
            raise ScenarioError(key, str(exc)) from None
        spec = f.to_dict()
        for a in agents:
            if is_seeded(spec['profile']) and not shared:
                # every agent its own stream (shared: true gives all the entry's one seed)
                out.append(FaultEntry(a, channel, dict(spec, seed=agent_noise_seed(
                    spec['seed'], a))))
            else:
                out.append(FaultEntry(a, channel, spec))
    return tuple(out)


def _initial(d, n, N):
    d = mapping(d, 'initial')
    check_keys(d, 'initial', ('seed', 'low', 'high', 'leader', 'followers'))
    seed = d.get('seed', 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError('initial.seed', f'must be a non-negative integer, got {seed!r}')
    low = number(d.get('low', -1.0), 'initial.low', max_abs=MAX_INITIAL_ABS)
    high = number(d.get('high', 1.0), 'initial.high', max_abs=MAX_INITIAL_ABS)
    if not high > low:
        raise ScenarioError('initial.high', 'must be greater than initial.low')
    # Leader first, then followers 1..N, each uniform per component: documented order.
    rng = np.random.default_rng(seed)
    x0 = rng.uniform(low, high, n)
    xs = rng.uniform(low, high, (N, n))
    if d.get('leader') is not None:
        x0 = vector(d['leader'], 'initial.leader', n)
    if d.get('followers') is not None:
        f = d['followers']
        if not isinstance(f, list) or len(f) != N:
            raise ScenarioError('initial.followers', f'must list {N} state vectors (one per '
                                'follower)')
        xs = np.array([vector(v, f'initial.followers[{k}]', n) for k, v in enumerate(f)])
    return x0, xs, seed


def parse_scenario(raw: Any, source: str = '') -> Scenario:
    """Validate a scenario dict; see the module doc."""
    if not isinstance(raw, dict):
        raise ScenarioError('', f'{source or "scenario"}: top level must be a mapping')
    check_keys(raw, '(top level)', TOP_KEYS)
    for k in ('name', 'description'):
        if raw.get(k) is not None and not isinstance(raw[k], (str, int, float)):
            raise ScenarioError(k, f'must be a string, got {type(raw[k]).__name__}')
    plant = _plant(raw.get('plant'))
    graph = _graph(raw.get('graph'))
    N = graph.num_followers
    protocol = raw.get('protocol', 'standard')
    if protocol not in PROTOCOLS:
        raise ScenarioError('protocol', f'must be one of {PROTOCOLS}, got {protocol!r}')
    design = _design(raw.get('design'), plant.n, plant.m)
    lim = mapping(raw.get('limits'), 'limits')
    check_keys(lim, 'limits', ('fault_value',))
    fault_limit = number(lim.get('fault_value', FAULT_VALUE_LIMIT), 'limits.fault_value',
                         positive=True)
    faults = _faults(raw.get('faults'), plant, N, fault_limit)
    x0, xs, seed = _initial(raw.get('initial'), plant.n, N)
    sim = mapping(raw.get('simulation'), 'simulation')
    check_keys(sim, 'simulation', ('dt', 'duration', 'realtime_rate', 'discretization'))
    scheme = check_scheme(sim.get('discretization', DEFAULT_SCHEME))
    dt = number(sim.get('dt', 0.001), 'simulation.dt', positive=True)
    duration = number(sim.get('duration', 30.0), 'simulation.duration', positive=True)
    rate = number(sim.get('realtime_rate', 100.0), 'simulation.realtime_rate', positive=True)
    if dt < MIN_DT:
        raise ScenarioError('simulation.dt', f'must be at least {MIN_DT:g} s, got {dt:g}')
    if rate > MAX_RATE:
        raise ScenarioError('simulation.realtime_rate',
                            f'must be at most {MAX_RATE:g} Hz, got {rate:g}')
    if duration < dt:
        raise ScenarioError('simulation.duration', f'must be at least one step (dt = {dt})')
    for step, what in ((dt, 'dt'), (1.0 / rate, '1 / realtime_rate')):
        if duration / step > MAX_STEPS:
            raise ScenarioError('simulation.duration',
                                f'{duration:g} s at {what} = {step:g} s is {duration / step:.3g} '
                                f'steps, more than the limit of {MAX_STEPS:.3g}')
    if abs(duration / dt - round(duration / dt)) > 1e-6:
        raise ScenarioError('simulation.duration', f'must be a whole number of steps dt = {dt}')
    met = mapping(raw.get('metrics'), 'metrics')
    check_keys(met, 'metrics', ('index_components',))
    default_idx = ['y1', 'y2'] if {'y1', 'y2'} <= set(plant.state_names) else 'all'
    idx = _components(met.get('index_components', default_idx), 'metrics.index_components',
                      plant.state_names)
    if idx == 'all':
        idx = list(range(plant.n))
    if not idx:
        raise ScenarioError('metrics.index_components', 'must name at least one component')
    if len(set(map(repr, idx))) != len(idx):
        raise ScenarioError('metrics.index_components', f'lists a component twice: {idx}')
    for c in idx:
        if isinstance(c, bool) or not isinstance(c, int) or not 0 <= c < plant.n:
            raise ScenarioError('metrics.index_components', f'component {c!r} out of range')
    if source:   # paths a scenario names are resolved against (and confined to) its folder
        design = replace(design, gains_dir=str(Path(source).resolve().parent))
    name = raw.get('name', Path(source).stem if source else 'scenario')
    return Scenario(name=str(name), description=str(raw.get('description', '')), plant=plant,
                    graph=graph, protocol=protocol, design=design, faults=faults, leader_x0=x0,
                    followers_x0=xs, seed=seed, dt=dt, duration=duration, realtime_rate=rate,
                    index_components=tuple(idx), discretization=scheme,
                    fault_value_limit=fault_limit, source=str(source), raw=raw)


def scenario_dirs() -> list:
    """
    Where bare scenario names are looked up.

    The checkout's config/ (when running from a source tree), then the installed package's
    share/resilient_mas_ros/config.
    """
    dirs = []
    src = Path(__file__).resolve().parents[2]
    if (src / 'package.xml').is_file() and (src / 'config').is_dir():
        dirs.append(src / 'config')
    try:
        from ament_index_python.packages import get_package_share_directory
        share = Path(get_package_share_directory('resilient_mas_ros')) / 'config'
    except Exception:   # noqa: BLE001 - not installed through ament (or no ament index)
        share = None
    if share is not None and share.is_dir() and share not in dirs:
        dirs.append(share)
    return dirs


def resolve_scenario(path: PathLike) -> Path:
    """
    Return the scenario file for a path or a bare name.

    Return a scenario file path, or a bare name (``paper_theorem4`` or ``paper_theorem4.yaml``)
    looked up in :func:`scenario_dirs`; an unknown name is returned as it is (then loading it fails
    with a message naming the places searched).
    """
    p = Path(path)
    if p.is_file() or p.parent != Path('.'):
        return p
    for d in scenario_dirs():
        for cand in (d / p.name, d / f'{p.name}.yaml'):
            if cand.is_file():
                return cand
    return p


def known_scenarios() -> list:
    """Bare names that :func:`resolve_scenario` finds, sorted."""
    return sorted({f.stem for d in scenario_dirs() for f in d.glob('*.yaml')})


def load_scenario(path: PathLike) -> Scenario:
    """
    Read and validate a scenario YAML file, by path or bare name.

    Read and validate a scenario YAML file (bounded: see :mod:`.yaml_loader`), given as a path or a
    bare name (:func:`resolve_scenario`).
    """
    given = Path(path)
    path = resolve_scenario(path)
    if given.parent == Path('.') and not path.exists():
        where = ', '.join(str(d) for d in scenario_dirs()) or 'no config/ directory found'
        raise ScenarioError('', f'no scenario file {str(given)!r} and no scenario of that '
                            f'name in {where} (known: {", ".join(known_scenarios())})')
    return parse_scenario(read_yaml_file(path), str(path))


__all__ = ['Scenario', 'FaultEntry', 'known_scenarios', 'load_scenario', 'parse_scenario',
           'replace', 'resolve_scenario', 'scenario_dirs']
