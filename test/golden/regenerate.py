#!/usr/bin/env python3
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
Regenerate test/golden/golden.json, the reference of test/test_golden.py.

Regeneration is legitimate ONLY for a deliberate numerical change (a different
discretization, a changed equation, a changed scenario file), committed together with the
change and the reason in the commit message. Never regenerate to make a restructuring pass:
a restructuring must reproduce the golden series (within the tolerance of golden_runs.RTOL).

Usage (from the repository root, after ``source scripts/env.sh``):
    python test/golden/regenerate.py              # in-process runs and the lockstep run
    python test/golden/regenerate.py --no-lockstep   # keep the stored lockstep digest
The lockstep run starts real processes (leader, four followers, injector) in a private ROS
domain with loopback-only discovery, as the integration tests do. Then the comparison runs
again under every kernel of golden_runs.KERNELS (compare.py, one subprocess each), and the
largest deviation is recorded as ``spread``; a spread above 1 % of the tolerance refuses to
write (the tolerance would then be too tight for the machines the tests run on).
"""
import argparse
import json
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))

import golden_runs as g  # noqa: E402


def lockstep_run():
    """Run the lockstep team once and return its digest."""
    from ros_procs import Procs, start_team

    env = dict(os.environ, ROS_DOMAIN_ID=str(random.randint(1, 200)),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        procs = Procs(env, tmp / 'logs')
        traj = {i: tmp / f'f{i}.npz' for i in range(1, 5)}
        try:
            start_team(procs, f'config/{g.LOCKSTEP_SCENARIO}.yaml', 'lockstep',
                       g.LOCKSTEP_DURATION,
                       follower_extra={i: {'trajectory_file': str(traj[i])} for i in traj})
            codes = procs.wait(['leader'] + [f'follower_{i}' for i in traj], timeout=180)
        finally:
            procs.stop_all()
        if any(c != 0 for c in codes.values()):
            sys.exit(f'regenerate: the lockstep run failed: {codes}; logs were in {tmp}')
        return g.lockstep_digest(traj)


def _differs(new, old):
    """Whether ``new`` differs from ``old`` beyond the tolerance (also an old-format digest)."""
    if not old:
        return True
    if 'index_every' not in old:     # the bit-exact format: index samples every 1000 steps
        step = old['every'] // new['index_every']
        return g._rel(new['index'][::step], old['index']) > g.RTOL
    return bool(g.compare(new, old)[1])


def measure_spread():
    """``{kernel: worst relative deviation}`` of compare.py under every kernel of KERNELS."""
    spread = {}
    for label, extra in g.KERNELS:
        print(f'regenerate: spread under {label}', file=sys.stderr, flush=True)
        res = subprocess.run([sys.executable, str(HERE / 'compare.py'), '--rtol', '0'],
                             env=dict(os.environ, **extra), capture_output=True, text=True)
        if res.returncode == -signal.SIGILL:
            spread[label] = 'not loadable on this CPU (SIGILL)'
            continue
        if res.returncode not in (0, 1):
            sys.exit(f'regenerate: compare.py under {label} failed ({res.returncode}): '
                     f'{res.stderr[-2000:]}')
        runs = json.loads(res.stdout)['runs']
        spread[label] = max(r['worst'] for r in runs.values())
    return spread


def main():
    """Recompute the golden digests and write golden.json."""
    ap = argparse.ArgumentParser(description=__doc__.strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--no-lockstep', action='store_true',
                    help='keep the stored lockstep digest instead of rerunning it')
    args = ap.parse_args()
    old = json.loads(g.GOLDEN.read_text()) if g.GOLDEN.is_file() else {}
    out = {'platform': g.platform_record(), 'rtol': g.RTOL, 'spread': None,
           'in_process': {}, 'lockstep': old.get('lockstep')}
    for key, sc, prot, engine, duration in g.in_process_keys():
        print(f'regenerate: {key}', file=sys.stderr, flush=True)
        out['in_process'][key] = g.in_process(sc, prot, engine, duration)
    if not args.no_lockstep:
        print('regenerate: lockstep run (real processes)', file=sys.stderr, flush=True)
        out['lockstep'] = lockstep_run()
    g.GOLDEN.write_text(json.dumps(out, indent=1) + '\n')
    out['spread'] = spread = measure_spread()
    worst = max((v for v in spread.values() if isinstance(v, float)), default=0.0)
    if worst > g.RTOL / 100:
        sys.exit(f'regenerate: the spread over kernels, {worst:.3g}, is above 1 % of the '
                 f'tolerance {g.RTOL:g}: {spread}')
    g.GOLDEN.write_text(json.dumps(out, indent=1) + '\n')
    changed = [k for k in out['in_process']
               if _differs(out['in_process'][k], old.get('in_process', {}).get(k))]
    if _differs(out['lockstep'], old.get('lockstep')):
        changed.append('lockstep')
    print(f'regenerate: wrote {g.GOLDEN}; changed: {changed or "nothing"}', file=sys.stderr)


if __name__ == '__main__':
    main()
