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
The team across three hosts (network namespaces, root only) over a lossy, delayed link.

For each loss rate, makes the test bed of test/netns.py (host 1: injector, monitor, leader;
host 2: followers 1, 2; host 3: followers 3, 4 behind a userspace link with that loss each way
and a fixed delay), runs the scenario in realtime with the per-agent scripts and ``--network``,
and prints the index over the last third against the in-process run at the realtime step.
``--latency`` also measures the latency of one reliable stamped topic from host 1 to host 3
with Fast DDS's defaults and with the shipped profile config/fastdds_network.xml.

``--lockstep-runs N`` instead runs the team N times in lockstep over that link (each run's
own seed for the link's loss) and counts the runs whose every follower trajectory is bit for
bit the in-process one, and the runs that stalled (a node that exited non-zero).

Usage (root)::

    .venv/bin/python benchmarks/bench_network.py --loss 0 0.05 0.2 --delay 0.02 --latency
    .venv/bin/python benchmarks/bench_network.py --lockstep-runs 20 --loss 0.1 --delay 0 \
        --duration 1 --scenario config/paper_theorem3.yaml
"""
import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))

import netns  # noqa: E402
from ros_procs import Procs  # noqa: E402

PROBE = ROOT / 'test' / 'helpers' / 'latency_probe.py'


def base_env(domain):
    env = dict(os.environ)
    env.update({'ROS_DOMAIN_ID': str(domain), 'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
                'AMENT_PREFIX_PATH': env.get('AMENT_PREFIX_PATH') or sys.prefix,
                'PYTHONUNBUFFERED': '1', 'PYTHONPATH': str(ROOT)})
    env.pop('FASTDDS_DEFAULT_PROFILES_FILE', None)
    return env


def team_run(scenario, duration, loss, delay, seed, domain):
    with tempfile.TemporaryDirectory() as tmp:
        procs = Procs(base_env(domain), Path(tmp) / 'logs')
        with netns.Testbed(3, lossy={3: (loss, delay)}, seed=seed, logdir=tmp) as tb:
            try:
                summary = netns.start_team_on_hosts(tb, procs, scenario, 'realtime', duration,
                                                    domain, tmp)
                names = ['leader', 'monitor'] + [f'follower_{i}' for i in range(1, 5)]
                codes = procs.wait(names, timeout=duration + 240)
            finally:
                procs.stop_all()
            tb.close()
            stats = tb.link_stats(3)
        if any(codes.values()):
            return {'loss': loss, 'failed': codes}
        s = json.loads(Path(summary).read_text())
        return {'loss': loss, 'delay': delay, 'index_mean_last_third':
                s['index_mean_last_third'], 'steps_scored': s['steps_scored'], 'link': stats}


def lockstep_runs(scenario, duration, loss, delay, runs, seed, domain):
    """Return ``(identical, stalled, lines)`` over ``runs`` lockstep runs across the hosts."""
    import numpy as np
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    sc = load_scenario(scenario).with_overrides(duration=duration)
    ref = simulate(sc, design_for(sc), engine='agents')
    identical = stalled = 0
    lines = []
    for r in range(runs):
        with tempfile.TemporaryDirectory() as tmp:
            procs = Procs(base_env(domain), Path(tmp) / 'logs')
            with netns.Testbed(3, lossy={3: (loss, delay)}, seed=seed + r, logdir=tmp) as tb:
                try:
                    netns.start_team_on_hosts(tb, procs, scenario, 'lockstep', duration, domain,
                                              tmp, trajectories=True)
                    names = ['leader', 'monitor'] + [f'follower_{i}' for i in range(1, 5)]
                    codes = procs.wait(names, timeout=duration * 60 + 240)
                finally:
                    procs.stop_all()
                tb.close()
                stats = tb.link_stats(3)
            bad = {n: c for n, c in codes.items() if c}
            if bad:
                stalled += 1
                why = {n: procs.log(n).strip().splitlines()[-1:] for n in bad}
                lines.append(f'run {r + 1}: stalled {bad} {why}')
                continue
            same = all(np.array_equal(np.load(Path(tmp) / f'f{i}.npz')['x'], ref.x[i - 1])
                       for i in range(1, 5))
            identical += same
            lines.append(f'run {r + 1}: {"bit-identical" if same else "DIFFERS"}, link {stats}')
        print(lines[-1], flush=True)
    return identical, stalled, lines


def latency(loss, delay, profile, domain, count=500, rate=100.0):
    env = base_env(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    if profile:
        env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(ROOT / 'config' / 'fastdds_network.xml')
    with netns.Testbed(3, lossy={3: (loss, delay)}) as tb:
        sub = subprocess.Popen(tb.exec_argv(3, [sys.executable, str(PROBE), 'sub', str(count),
                                                '90']), env=env, stdout=subprocess.PIPE,
                               text=True)
        pub = subprocess.Popen(tb.exec_argv(1, [sys.executable, str(PROBE), 'pub', str(count),
                                                str(rate)]), env=env)
        out = sub.communicate(timeout=150)[0]
        pub.wait(timeout=60)
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--scenario', default=str(ROOT / 'config' / 'paper_theorem4.yaml'))
    ap.add_argument('--duration', type=float, default=30.0)
    ap.add_argument('--loss', type=float, nargs='+', default=[0.0, 0.05, 0.2])
    ap.add_argument('--delay', type=float, default=0.02)
    ap.add_argument('--seed', type=int, default=8)
    ap.add_argument('--domain', type=int, default=151)
    ap.add_argument('--latency', action='store_true')
    ap.add_argument('--lockstep-runs', type=int, default=0, metavar='N')
    a = ap.parse_args()
    why = netns.unavailable()
    if why:
        sys.exit(f'bench_network: {why}')
    if a.lockstep_runs:
        for loss in a.loss:
            same, stalled, _ = lockstep_runs(a.scenario, a.duration, loss, a.delay,
                                             a.lockstep_runs, a.seed, a.domain)
            print(f'lockstep, loss {loss:.0%}, delay {a.delay * 1e3:g} ms: {same} of '
                  f'{a.lockstep_runs} runs bit-identical to in-process, {stalled} stalled',
                  flush=True)
        return
    from resilient_mas_ros.core.design_files import design_for
    from resilient_mas_ros.core.scenario import load_scenario
    from resilient_mas_ros.core.simulator import simulate

    sc = load_scenario(a.scenario).with_overrides(duration=a.duration)
    ref = simulate(sc, design_for(sc), dt=1.0 / sc.realtime_rate).statistics()[
        'index_mean_last_third']
    print(f'in-process at the realtime step: index over the last third {ref:.3f}', flush=True)
    if a.latency:
        for profile in (False, True):
            r = latency(0.05, a.delay, profile, a.domain)
            print(f'latency host 1 -> host 3, 5 % loss, {a.delay * 1e3:g} ms delay, '
                  f'{"profile" if profile else "defaults"}: {json.dumps(r)}', flush=True)
    for loss in a.loss:
        r = team_run(a.scenario, a.duration, loss, a.delay, a.seed, a.domain)
        if 'failed' in r:
            print(f'loss {loss:.0%}: run failed {r["failed"]}', flush=True)
            continue
        idx = r['index_mean_last_third']
        print(f'loss {loss:.0%}, delay {a.delay * 1e3:g} ms: index {idx:.3f}'
              f' ({idx / ref:.3f} x in-process), link {r["link"]}',
              flush=True)


if __name__ == '__main__':
    main()
