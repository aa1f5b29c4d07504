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
Benchmark: simulated seconds per wall second of the in-process simulator.

30 s runs at the scenario's 1 ms step (30,000 steps): the paper scenarios (4 followers) and
the generated teams config/scale_16/64/100.yaml, both engines; median of ``--repeat`` runs
(``--agents-max N`` skips the slow agent-by-agent engine above N followers). ``--json`` prints,
as the last line, one object ``{"runs": [{scenario, N, protocol, engine, wall_s,
x_real_time}, ...], "load_average": ...}``.

Usage: python benchmarks/bench_simulator.py [--repeat 3] [--json] [--scenarios a,b]
"""
import argparse
import json
import os
from pathlib import Path
import statistics
import time

from resilient_mas_ros.core.design_files import design_for
from resilient_mas_ros.core.scenario import load_scenario
from resilient_mas_ros.core.simulator import ENGINES, simulate

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = 'paper_theorem3,paper_theorem4,scale_16,scale_64,scale_100'


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--scenarios', default=DEFAULT, help=f'comma-separated (default {DEFAULT})')
    ap.add_argument('--engines', default=','.join(ENGINES))
    ap.add_argument('--agents-max', type=int, default=16,
                    help='largest team run with the agents engine (default 16)')
    ap.add_argument('--standard', action='store_true',
                    help='also time the standard protocol (5)')
    ap.add_argument('--json', action='store_true', help='print one JSON object as the last line')
    args = ap.parse_args()
    print(f'{"scenario":<16} {"N":>4} {"protocol":<9} {"engine":<8} {"steps":>6} {"wall s":>7} '
          f'{"x real time":>11}')
    runs = []
    load0 = os.getloadavg()
    for name in args.scenarios.split(','):
        sc = load_scenario(ROOT / 'config' / f'{name}.yaml')
        d = design_for(sc)
        for protocol in (sc.protocol, 'standard') if args.standard else (sc.protocol,):
            for engine in args.engines.split(','):
                if engine == 'agents' and sc.num_followers > args.agents_max:
                    continue
                walls = []
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    simulate(sc, d, protocol, engine=engine)
                    walls.append(time.perf_counter() - t0)
                w = statistics.median(walls)
                runs.append({'scenario': name, 'N': sc.num_followers, 'protocol': protocol,
                             'engine': engine, 'steps': sc.num_steps, 'wall_s': round(w, 4),
                             'x_real_time': round(sc.duration / w, 2)})
                print(f'{name:<16} {sc.num_followers:>4} {protocol:<9} {engine:<8} '
                      f'{sc.num_steps:>6} {w:>7.2f} {sc.duration / w:>10.1f}x', flush=True)
    if args.json:
        print(json.dumps({'runs': runs, 'repeat': args.repeat,
                          'load_average': [round(x, 2) for x in load0 + os.getloadavg()]}))


if __name__ == '__main__':
    main()
