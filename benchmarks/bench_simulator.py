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
Benchmark: simulated seconds per wall second of the in-process simulator, beside a compiled loop.

30 s runs at the scenario's 1 ms step (30,000 steps): the paper scenarios (4 followers) and
the generated teams config/scale_16/64/100.yaml. Engines, side by side in one run:

- ``batched``: the default engine (its linear path's loop compiled: core/kernels.py);
- ``batched_numpy``: the same engine with its numpy loop (``compiled=False``; the engine before
  the compiled loop, and the one used where numba does not import);
- ``agents``: agent by agent, the nodes' code (skipped above ``--agents-max`` followers);
- ``reference``: an independent compiled (numba) loop of the same per-step work (leader,
  protocol step with the shared vectors and the in-neighbour sums, plant step), written
  plainly, agent after agent, storing x, z and u of every step: the compiled limit the engine
  is measured against. Only its loop is timed (its inputs, the matrices and the fault series,
  are made before the clock starts; its compilation too), while every engine is timed from
  the scenario to the finished result.

Median of ``--repeat`` runs after one untimed run of each engine, on the wall clock (default)
or, with ``--clock cpu``, on this
process's CPU time (figures that hold beside other work on a shared machine). ``--json``
prints, as the last line, one object ``{"runs": [{scenario, N, protocol, engine, wall_s,
x_real_time}, ...], "ratios": [{scenario, N, protocol, batched_over_reference,
batched_over_numpy}], "clock": ..., "load_average": ...}`` (``wall_s``: seconds on the clock
chosen).

Usage: python benchmarks/bench_simulator.py [--repeat 3] [--json] [--scenarios a,b]
"""
import argparse
import json
import os
from pathlib import Path
import statistics
import time

import numba
import numpy as np
from resilient_mas_ros.core.agents import FollowerAgent, LeaderAgent
from resilient_mas_ros.core.design_files import design_for
from resilient_mas_ros.core.scenario import load_scenario
from resilient_mas_ros.core.simulator import simulate

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = 'paper_theorem3,paper_theorem4,scale_16,scale_64,scale_100'
ENGINES = ('batched', 'batched_numpy', 'agents', 'reference')


@numba.njit(cache=True)
def reference_loop(Ml, M, S, nbr_ptr, nbr_idx, nbr_w, pinned, P, ds, da, x0, x, z, u):
    """Plain compiled loop: ``x``, ``z``, ``u`` (N, T, .) and ``x0`` (T, n) from row 0."""
    N, T, n = x.shape
    nz, m = z.shape[2], u.shape[2]
    w = nz + n
    v = np.zeros((N, w + 2 * n))
    sh = np.empty((N, n))
    for k in range(T - 1):
        for r in range(n):
            acc = 0.0
            for c in range(n):
                acc += Ml[r, c] * x0[k, c]
            x0[k + 1, r] = acc
        for i in range(N):
            for c in range(nz):
                v[i, c] = z[i, k, c]
            for c in range(n):
                v[i, nz + c] = x[i, k, c] + ds[i, k, c]
            for r in range(n):
                acc = 0.0
                for c in range(w):
                    acc += S[i, r, c] * v[i, c]
                sh[i, r] = acc
        for i in range(N):
            for r in range(n):
                acc = 0.0
                for p in range(nbr_ptr[i], nbr_ptr[i + 1]):
                    acc += nbr_w[p] * sh[nbr_idx[p], r]
                v[i, w + r] = acc
                v[i, w + n + r] = x0[k, r] if pinned[i] else 0.0
            for r in range(nz + m):
                acc = 0.0
                for c in range(w + 2 * n):
                    acc += M[i, r, c] * v[i, c]
                if r < nz:
                    z[i, k + 1, r] = acc
                else:
                    u[i, k, r - nz] = acc
            for r in range(n):
                acc = 0.0
                for c in range(n):
                    acc += P[r, c] * x[i, k, c]
                for c in range(m):
                    acc += P[r, n + c] * (u[i, k, c] + da[i, k, c])
                x[i, k + 1, r] = acc


def reference_inputs(sc, d, protocol):
    """Return the reference loop's arguments for a run of ``sc`` (from the agents' parts)."""
    dt, T = sc.dt, sc.num_steps + 1
    leader = LeaderAgent(sc, dt)
    agents = [FollowerAgent(sc, d, i, protocol, dt) for i in sc.graph.agent_ids]
    protos = [a.protocol for a in agents]
    n, m, N, nz = sc.plant.n, sc.plant.m, len(agents), protos[0].nz
    t = np.arange(T) * dt
    ds, da = np.zeros((N, T, n)), np.zeros((N, T, m))
    for i, a in enumerate(agents):
        if a.sensor.faults:
            ds[i] = a.sensor.delta_series(t)
        if a.actuator.faults:
            da[i] = a.actuator.delta_series(t)
    nbrs = [list(q.in_weights.items()) for q in protos]
    x0, x = np.zeros((T, n)), np.zeros((N, T, n))
    x0[0] = leader.x
    x[:, 0] = [a.plant.x for a in agents]
    return (np.ascontiguousarray(leader.step_matrix),
            np.stack([q.step_matrix for q in protos]),
            np.stack([q.shared_matrix for q in protos]),
            np.cumsum([0] + [len(b) for b in nbrs]).astype(np.int64),
            np.array([j - 1 for b in nbrs for j, _ in b], dtype=np.int64),
            np.array([a for b in nbrs for _, a in b]),
            np.array([q.needs_leader for q in protos]),
            np.ascontiguousarray(agents[0].plant.step_matrix), ds, da,
            x0, x, np.zeros((N, T, nz)), np.zeros((N, T, m)))


CLOCKS = {'wall': time.perf_counter, 'cpu': time.process_time}


def time_reference(sc, d, protocol, clock=time.perf_counter):
    """Return the seconds of the reference loop over the whole run (inputs made first)."""
    args = reference_inputs(sc, d, protocol)
    reference_loop(*args)                         # compiles (or loads the cache) on a first call
    args = reference_inputs(sc, d, protocol)
    t0 = clock()
    reference_loop(*args)
    return clock() - t0


def time_engine(sc, d, protocol, engine, clock=time.perf_counter):
    """Return the seconds of one simulate() call, scenario to result."""
    kind, compiled = ('batched', engine == 'batched') if engine.startswith('batched') \
        else (engine, None)
    t0 = clock()
    simulate(sc, d, protocol, engine=kind, compiled=compiled)
    return clock() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--scenarios', default=DEFAULT, help=f'comma-separated (default {DEFAULT})')
    ap.add_argument('--engines', default=','.join(ENGINES),
                    help=f'comma-separated, of {", ".join(ENGINES)}')
    ap.add_argument('--agents-max', type=int, default=16,
                    help='largest team run with the agents engine (default 16)')
    ap.add_argument('--standard', action='store_true',
                    help='also time the standard protocol (5)')
    ap.add_argument('--clock', choices=sorted(CLOCKS), default='wall',
                    help="'wall' (default) or 'cpu': this process's CPU time")
    ap.add_argument('--json', action='store_true', help='print one JSON object as the last line')
    args = ap.parse_args()
    clock = CLOCKS[args.clock]
    engines = args.engines.split(',')
    bad = [e for e in engines if e not in ENGINES]
    if bad:
        ap.error(f'unknown engines {bad}: choose from {", ".join(ENGINES)}')
    print(f'{"scenario":<16} {"N":>4} {"protocol":<9} {"engine":<13} {"steps":>6} '
          f'{args.clock + " s":>7} {"x real time":>11}')
    runs, ratios = [], []
    load0 = os.getloadavg()
    for name in args.scenarios.split(','):
        sc = load_scenario(ROOT / 'config' / f'{name}.yaml')
        d = design_for(sc)
        simulate(sc, d, steps=10)                 # the compiled loop loaded before any clock
        for protocol in (sc.protocol, 'standard') if args.standard else (sc.protocol,):
            speed = {}
            for engine in engines:
                if engine == 'agents' and sc.num_followers > args.agents_max:
                    continue
                # one untimed run first (a sweep's worker runs many): the first full-size run
                # of a process pays its first large allocations, and timed it made the first
                # scenario's engine look up to twice as slow as the same scenario timed second
                walls = [time_reference(sc, d, protocol, clock) if engine == 'reference' else
                         time_engine(sc, d, protocol, engine, clock)
                         for _ in range(args.repeat + 1)][1:]
                w = statistics.median(walls)
                speed[engine] = sc.duration / w
                runs.append({'scenario': name, 'N': sc.num_followers, 'protocol': protocol,
                             'engine': engine, 'steps': sc.num_steps, 'wall_s': round(w, 4),
                             'x_real_time': round(sc.duration / w, 2)})
                print(f'{name:<16} {sc.num_followers:>4} {protocol:<9} {engine:<13} '
                      f'{sc.num_steps:>6} {w:>7.3f} {sc.duration / w:>10.1f}x', flush=True)
            if 'batched' in speed and ('reference' in speed or 'batched_numpy' in speed):
                row = {'scenario': name, 'N': sc.num_followers, 'protocol': protocol}
                for other in ('reference', 'batched_numpy'):
                    if other in speed:
                        row[f'batched_over_{other.split("_")[-1]}'] = \
                            round(speed['batched'] / speed[other], 3)
                ratios.append(row)
                print(f'{"":<16} {"":>4} {protocol:<9} batched ÷ '
                      + ', '.join(f'{k.split("_over_")[1]} {v:.2f}' for k, v in row.items()
                                  if k.startswith('batched_over_')), flush=True)
    if args.json:
        print(json.dumps({'runs': runs, 'ratios': ratios, 'repeat': args.repeat,
                          'clock': args.clock,
                          'load_average': [round(x, 2) for x in load0 + os.getloadavg()]}))


if __name__ == '__main__':
    main()
