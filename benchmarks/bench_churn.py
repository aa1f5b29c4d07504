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
Benchmark: whether the middleware survives participants that come and go (not always).

``--processes`` worker processes on one ROS domain each create a participant (an rclpy
context and a node with four publishers and four subscriptions on shared topics), publish and
spin for ``--life`` s, destroy it, and start over, ``--cycles`` times: every worker meanwhile
sees the others' participants and endpoints appear and go, as every node of a team does when
helper processes, CLI commands or other runs come and go on its domain. A worker that completes
no cycle for ``--stall`` s is hung: its native stacks are taken with gdb (when installed), the
Fast DDS frames of its threads printed, and it is killed. Per worker: cycles completed, hung or
not, and where. ``--json`` prints one object as the last line. Exit 0 whatever it finds (this
measures the middleware; nothing here is the project's code).

Usage: python benchmarks/bench_churn.py [--processes 4] [--cycles 400] [--life 0.3]
[--stall 60] [--domain D] [--profile XML] [--json]
"""
import argparse
import json
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import sys, time
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
cycles, life, tag = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
for k in range(cycles):
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = Node(f'churn_{tag}_{k}', context=ctx)
    pubs = [node.create_publisher(Float64MultiArray, f'/churn_{j}', 10) for j in range(4)]
    for j in range(4):
        node.create_subscription(Float64MultiArray, f'/churn_{j}', lambda m: None, 10)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    end = time.monotonic() + life
    while time.monotonic() < end:
        for p in pubs:
            p.publish(Float64MultiArray(data=[1.0] * 8))
        ex.spin_once(timeout_sec=0.01)
    ex.shutdown()
    node.destroy_node()
    ctx.shutdown()
    print(k + 1, flush=True)
"""

# Fast DDS frames worth naming in a hung thread's stack (the locks and timers it waits in)
FRAMES = re.compile(r'eprosima::fastdds::(?:rtps|dds)::(?:detail::)?([A-Za-z_:]+)\(')


def native_stacks(pid):
    """Return {thread name: [Fast DDS frames, innermost first]} of a process (gdb), or {}."""
    if shutil.which('gdb') is None:
        return {}
    out = subprocess.run(['gdb', '-p', str(pid), '-batch', '-ex', 'thread apply all bt 20'],
                         capture_output=True, text=True, timeout=120).stdout
    stacks, name = {}, None
    for line in out.splitlines():
        m = re.match(r'Thread \d+ \(Thread 0x[0-9a-f]+ \(LWP (\d+)\) "([^"]*)"\)', line)
        if m:
            name = f'{m.group(2)} ({m.group(1)})'
            stacks[name] = []
        elif name is not None and line.startswith('#'):
            stacks[name] += FRAMES.findall(line)
    return {n: f for n, f in stacks.items() if f}


def run(processes, cycles, life, stall, domain, profile=None):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env.pop('FASTDDS_DEFAULT_PROFILES_FILE', None)   # Fast DDS's defaults, or the one asked for
    if profile:
        env['FASTDDS_DEFAULT_PROFILES_FILE'] = str(Path(profile).resolve())
    tmp = Path(tempfile.mkdtemp(prefix='bench_churn_'))
    script = tmp / 'worker.py'
    script.write_text(WORKER)
    workers = []
    for i in range(processes):
        path = tmp / f'worker_{i}.out'
        with open(path, 'w') as out:
            proc = subprocess.Popen([sys.executable, str(script), str(cycles), str(life),
                                     str(i)], env=env, stdout=out, stderr=subprocess.STDOUT)
        out = open(path)   # read from where the last look ended
        workers.append({'proc': proc, 'out': out, 'done': 0, 'last': time.monotonic(),
                        'hung': False, 'stacks': {}})
    start = time.monotonic()
    while any(w['proc'].poll() is None for w in workers):
        time.sleep(1.0)
        for i, w in enumerate(workers):
            lines = [ln for ln in w['out'].read().split() if ln.isdigit()]   # what is new
            if lines and int(lines[-1]) > w['done']:
                w['done'], w['last'] = int(lines[-1]), time.monotonic()
            if w['proc'].poll() is None and time.monotonic() - w['last'] > stall:
                w['hung'] = True
                w['stacks'] = native_stacks(w['proc'].pid)
                w['proc'].kill()
                w['proc'].wait()
                print(f'worker {i}: hung after {w["done"]} cycles', file=sys.stderr,
                      flush=True)
        if sys.stderr.isatty():   # progress on a terminal
            done = sum(w['done'] for w in workers)
            print(f'\r{done} of {processes * cycles} cycles, '
                  f'{sum(w["hung"] for w in workers)} hung, {time.monotonic() - start:.0f} s',
                  end='', file=sys.stderr, flush=True)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    for w in workers:
        w['out'].close()
    shutil.rmtree(tmp, ignore_errors=True)
    return {'processes': processes, 'cycles': cycles, 'life_s': life, 'stall_s': stall,
            'profile': profile,
            'wall_s': round(time.monotonic() - start, 1),
            'workers': [{'cycles_done': w['done'], 'hung': w['hung'],
                         'exit': w['proc'].returncode, 'fastdds_frames': w['stacks']}
                        for w in workers]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--processes', type=int, default=4)
    ap.add_argument('--cycles', type=int, default=400)
    ap.add_argument('--life', type=float, default=0.3, help='s a participant lives')
    ap.add_argument('--stall', type=float, default=60.0, help='s without a cycle: hung')
    ap.add_argument('--domain', type=int, default=None,
                    help='ROS domain (default: one leased for the run)')
    ap.add_argument('--profile', metavar='XML', default=None,
                    help='Fast DDS profile file for the workers, e.g. config/fastdds_team.xml '
                    "(default: none, Fast DDS's own settings)")
    ap.add_argument('--json', action='store_true')
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from resilient_mas_ros.domain_lease import lease_domain, MAX_DOMAIN
    if a.domain is None:
        with lease_domain(range(MAX_DOMAIN, 0, -1)) as lease:
            res = run(a.processes, a.cycles, a.life, a.stall, lease.domain, a.profile)
    else:
        res = run(a.processes, a.cycles, a.life, a.stall, a.domain, a.profile)
    for i, w in enumerate(res['workers']):
        state = 'HUNG' if w['hung'] else f'exit {w["exit"]}'
        print(f'worker {i}: {w["cycles_done"]} of {res["cycles"]} cycles, {state}')
        for thread, frames in w['fastdds_frames'].items():
            print(f'    {thread}: {" <- ".join(frames[:4])}')
    if a.json:
        print(json.dumps(res))
    return 0


if __name__ == '__main__':
    sys.exit(main())
