"""Benchmark: simulated seconds per wall second of the in-process simulator.

The 30 s paper scenarios, 4 followers, 1 ms step (30,000 steps), both engines; median of
``--repeat`` runs. Usage: python benchmarks/bench_simulator.py [--repeat 3]
"""
import argparse
from pathlib import Path
import statistics
import time

from resilient_mas_ros.cli_sim import design_for
from resilient_mas_ros.core.scenario import load_scenario
from resilient_mas_ros.core.simulator import simulate

ROOT = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument('--repeat', type=int, default=3)
    args = ap.parse_args()
    print(f'{"scenario":<16} {"protocol":<9} {"engine":<8} {"steps":>6} {"wall s":>7} '
          f'{"x real time":>11}')
    for name in ('paper_theorem3', 'paper_theorem4'):
        sc = load_scenario(ROOT / 'config' / f'{name}.yaml')
        d = design_for(sc)
        for protocol in (sc.protocol, 'standard'):
            for engine in ('batched', 'agents'):
                walls = []
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    simulate(sc, d, protocol, engine=engine)
                    walls.append(time.perf_counter() - t0)
                w = statistics.median(walls)
                print(f'{name:<16} {protocol:<9} {engine:<8} {sc.num_steps:>6} {w:>7.2f} '
                      f'{sc.duration / w:>10.1f}x', flush=True)


if __name__ == '__main__':
    main()
