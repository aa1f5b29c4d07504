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
Benchmark the distributed system: lockstep steps/s and realtime period statistics.

Starts leader + 4 followers + fault injector as real processes (private ROS domain, loopback):

* lockstep: paper_theorem4 for ``--lockstep-duration`` s of scenario time at dt = 1 ms;
  reports steps/s (from the start signal to the last follower's exit).
* realtime: paper_theorem4 at 100 Hz and 1 kHz for ``--realtime-duration`` s each; from every
  follower's tick log: mean tick period, p99 |period error|, and missed periods (ticks that had
  to catch up more than one step because the timer fired late).

Usage: python benchmarks/bench_distributed.py [--lockstep-duration 5] [--realtime-duration 10]
"""
import argparse
import os
from pathlib import Path
import random
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
from ros_procs import Procs, start_team  # noqa: E402

SCENARIO = 'config/paper_theorem4.yaml'


def env_for_run():
    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(1, 200)),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    return env


def run(mode, duration, rate=None, tmp=None):
    procs = Procs(env_for_run(), Path(tmp) / f'{mode}_{rate}' / 'logs')
    files = {i: Path(tmp) / f'{mode}_{rate}_f{i}.npz' for i in range(1, 5)}
    extra = {}
    if rate is not None:
        # the realtime rate is a scenario setting: pass a copy of the scenario with that rate
        import yaml
        raw = yaml.safe_load((ROOT / SCENARIO).read_text())
        raw['simulation']['realtime_rate'] = float(rate)
        sc_path = Path(tmp) / f'theorem4_{rate}hz.yaml'
        sc_path.write_text(yaml.safe_dump(raw))
        scenario = str(sc_path)
    else:
        scenario = SCENARIO
    try:
        start_team(procs, scenario, mode, duration, extra=extra,
                   follower_extra={i: {'trajectory_file': str(f)} for i, f in files.items()})
        t0 = time.monotonic()
        procs.wait(['leader'] + [f'follower_{i}' for i in files], timeout=60 + 60 * duration)
        wall = time.monotonic() - t0
    finally:
        procs.stop_all()
    return [np.load(f) for f in files.values()], wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip())
    ap.add_argument('--lockstep-duration', type=float, default=5.0)
    ap.add_argument('--realtime-duration', type=float, default=10.0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data, _ = run('lockstep', args.lockstep_duration, tmp=tmp)
        steps = len(data[0]['x']) - 1
        # time from the start signal (start_ns, wall clock) to the end: the leader log has it
        log = (Path(tmp) / 'lockstep_None' / 'logs' / 'leader.log').read_text()
        stamps = [float(ln.split('[')[2].split(']')[0]) for ln in log.splitlines()
                  if 'start' in ln or 'finished the run' in ln]
        elapsed = stamps[-1] - stamps[0]
        print(f'lockstep, 4 followers, dt = 1 ms: {steps} steps in {elapsed:.2f} s = '
              f'{steps / elapsed:.0f} steps/s ({steps / elapsed / 1000:.2f}x real time)')
        print(f'\n{"rate":>6} {"ticks":>6} {"mean period ms":>15} {"p99 |err| ms":>13} '
              f'{"missed periods":>15}')
        for rate in (100, 1000):
            data, _ = run('realtime', args.realtime_duration, rate=rate, tmp=tmp)
            periods, missed, ticks = [], 0, 0
            for d in data:
                t = d['tick_ns'].astype(float) * 1e-9
                periods.append(np.diff(t))
                missed += int(np.sum(d['tick_steps'] - 1))
                ticks += len(t)
            per = np.concatenate(periods)
            err = np.abs(per - 1.0 / rate)
            total = int(sum(len(d['x']) - 1 for d in data))
            print(f'{rate:>5}Hz {ticks:>6} {1e3 * per.mean():>15.3f} '
                  f'{1e3 * np.percentile(err, 99):>13.3f} '
                  f'{missed:>7} ({100 * missed / total:.2f} %)')


if __name__ == '__main__':
    main()
