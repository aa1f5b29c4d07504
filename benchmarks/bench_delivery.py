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
Benchmark: the CPU that one delivered state message costs, all threads of all processes.

The floor under every distributed figure: a follower step is one timer tick, one publish of
its shared vector and one delivery per in-neighbor. Each case runs a publisher node whose
step timer (``stepping.step_timer``, an EventsExecutor as in the nodes) publishes the
nodes' 4-value JointState (reused message, state QoS) ``--rate`` times per second for
``--duration`` s, and counts the CPU time (user + system, every thread, ``/proc/PID/stat``)
of every process of the case over that window:

* ``timer_only``: the tick alone (no publish);
* ``unmatched``: tick + publish, nobody subscribed;
* ``other_process``: tick + publish + delivery to a raw subscription (as the followers read)
  in a second process;
* ``same_process``: the subscribing node in the publisher's process and executor (what K
  followers per process give for an edge between two of them).

``timer_only`` and ``unmatched`` also run the second process, its node subscribed to another
topic (idle), so that ``other_process - unmatched`` is one delivery to another process; one
within a process is ``same_process`` minus the publisher process of ``unmatched``. Per case:
CPU per tick [us], in all and per process, and the messages received: a lost one fails the
benchmark (exit 1, no delivery figure). ``--json`` prints one object as the last line.

Usage: python benchmarks/bench_delivery.py [--rate 1000] [--duration 5]
[--executor events|single] [--json]
"""
import argparse
import json
import os
from pathlib import Path
import queue
import subprocess
import sys
import threading
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'test'))
from resilient_mas_ros.children import dies_with_this_process  # noqa: E402
from ros_procs import cpu_seconds  # noqa: E402

TOPIC = '/bench/delivery'
EXECUTOR = ['events']   # --executor

CHILD = r"""
import sys, time
import rclpy
from sensor_msgs.msg import JointState
from resilient_mas_ros.nodes import lifecycle, messages, qos, stepping
role, rate, count, topic = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
rclpy.init()
if sys.argv[5] == 'single':
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor()
else:
    ex = lifecycle.make_executor()   # the nodes' executor
got = [0]
def on_msg(data):
    got[0] += 1
if role in ('sub', 'pub_and_sub'):
    s = rclpy.create_node('bench_delivery_sub')
    s.create_subscription(JointState, topic, on_msg, qos.STATE_QOS, raw=True)
    ex.add_node(s)
if role == 'sub':
    print('ready', flush=True)
    try:   # until every message came, or SIGTERM (rclpy then shuts the context down)
        while rclpy.ok() and got[0] < count:
            ex.spin_once(timeout_sec=0.1)
    except Exception:   # noqa: BLE001 - the shutdown by the signal
        pass
    print(f'got {got[0]}', flush=True)
    sys.exit(0)
p = rclpy.create_node('bench_delivery_pub')
pub = p.create_publisher(JointState, '/bench/delivery', qos.STATE_QOS)
ex.add_node(p)
want = 0 if role in ('timer_only', 'unmatched') else 1
deadline = time.monotonic() + 30
while pub.get_subscription_count() < want:
    ex.spin_once(timeout_sec=0.05)
    if time.monotonic() > deadline:
        print('error: the subscriber was not matched within 30 s', flush=True)
        sys.exit(1)
buf = messages.JointStateBuffer(['y1', 'y1_dot', 'y2', 'y2_dot'])
x = [0.1, 0.2, 0.3, 0.4]
sent = [0]
publish = role != 'timer_only'
def tick():
    if sent[0] >= count:
        return
    sent[0] += 1
    if publish:
        pub.publish(buf.fill(x, sent[0]))
print('start', flush=True)
t0 = time.monotonic()
timer = stepping.step_timer(p, 1.0 / rate, tick)
while sent[0] < count or (role == 'pub_and_sub' and got[0] < count):
    ex.spin_once(timeout_sec=0.1)
    if time.monotonic() - t0 > 10 + 3 * count / rate:
        break
print(f'end {sent[0]} {time.monotonic() - t0:.3f} {got[0]}', flush=True)
lifecycle.linger(p)
"""


def child(role, rate, count, env, topic=TOPIC):
    proc = subprocess.Popen([sys.executable, '-c', CHILD, role, str(rate), str(count), topic,
                             EXECUTOR[0]],
                            stdout=subprocess.PIPE, text=True, env=env, cwd=ROOT,
                            start_new_session=True,
                            preexec_fn=dies_with_this_process())
    proc.lines = queue.Queue()

    def pump():
        for line in proc.stdout:
            proc.lines.put(line)
        proc.lines.put('')
    threading.Thread(target=pump, daemon=True).start()
    return proc


def expect(proc, word, what, timeout=60):
    """Return the first stdout line of ``proc`` that starts with ``word`` (bounded wait)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            line = proc.lines.get(timeout=max(deadline - time.monotonic(), 0.001))
        except queue.Empty:
            break
        if not line:
            raise SystemExit(f'bench_delivery: {what} ended before saying {word!r}')
        if line.startswith('error'):
            raise SystemExit(f'bench_delivery: {what}: {line.strip()}')
        if line.startswith(word):
            return line.split()
    raise SystemExit(f'bench_delivery: {what} did not say {word!r} within {timeout} s')


def run_case(role, rate, count, env):
    """
    One case; CPU per tick of each process (the publisher's first).

    Every case but ``same_process`` has a second process with a subscribing node: on the
    publisher's topic in ``other_process``, on another one (never matched, idle) in
    ``timer_only`` and ``unmatched``, so that ``other_process - unmatched`` is the delivery
    alone, not also a second process's idle threads.
    """
    procs = []
    try:
        if role != 'same_process':
            sub = child('sub', rate, count, env,
                        topic=TOPIC if role == 'other_process' else '/bench/idle')
            procs.append(sub)
            expect(sub, 'ready', 'the subscriber process')
        pub = child({'other_process': 'pub', 'same_process': 'pub_and_sub'}.get(role, role),
                    rate, count, env)
        procs.insert(0, pub)
        expect(pub, 'start', 'the publisher process')
        c0 = [cpu_seconds(p.pid) for p in procs]
        t0 = time.monotonic()
        end = expect(pub, 'end', 'the publisher process', timeout=30 + 3 * count / rate)
        c1 = [cpu_seconds(p.pid) for p in procs]
        wall = time.monotonic() - t0
        sent, received = int(end[1]), int(end[3])
        if len(procs) > 1:
            try:   # it ends by itself once every message came; else it is asked to
                procs[1].wait(timeout=5 if role == 'other_process' else 0.01)
            except subprocess.TimeoutExpired:
                procs[1].terminate()
            got = int(expect(procs[1], 'got', 'the subscriber process')[1])
            received = got if role == 'other_process' else received
        per = [round(1e6 * (b - a) / max(sent, 1), 1) for a, b in zip(c0, c1)]
        cpu = sum(b - a for a, b in zip(c0, c1))
        case = {'case': role, 'ticks': sent, 'received': received, 'wall_s': round(wall, 2),
                'cpu_s': round(cpu, 3), 'cpu_per_tick_us': round(1e6 * cpu / max(sent, 1), 1),
                'cpu_per_tick_us_by_process': per}
        if role in ('other_process', 'same_process'):
            case['lost'] = sent - received
        return case
    finally:
        for p in procs:
            if p.poll() is None:
                p.terminate()
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip(),
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--rate', type=float, default=1000.0, help='ticks per second (default 1000)')
    ap.add_argument('--duration', type=float, default=5.0, help='seconds per case (default 5)')
    ap.add_argument('--executor', choices=('events', 'single'), default='events',
                    help="the nodes' EventsExecutor (default) or rclpy's SingleThreadedExecutor")
    ap.add_argument('--json', action='store_true')
    args = ap.parse_args()
    if args.rate <= 0 or args.duration <= 0:
        ap.error('--rate and --duration must be positive')
    EXECUTOR[0] = args.executor
    from resilient_mas_ros.domain_lease import lease_random_domain
    lease = lease_random_domain()   # held until the benchmark exits: no other run there
    env = dict(os.environ, ROS_DOMAIN_ID=str(lease.domain))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    count = int(args.rate * args.duration)
    out = {'rate_hz': args.rate, 'duration_s': args.duration, 'executor': args.executor,
           'load_average_start': [round(x, 2) for x in os.getloadavg()], 'cases': []}
    for role in ('timer_only', 'unmatched', 'other_process', 'same_process'):
        case = run_case(role, args.rate, count, env)
        out['cases'].append(case)
        print(json.dumps(case), flush=True)
    by = {c['case']: c for c in out['cases']}
    lost = {c['case']: c['lost'] for c in out['cases'] if c.get('lost')}
    out['load_average_end'] = [round(x, 2) for x in os.getloadavg()]
    if lost:   # a delivery figure over messages that never came would be too small
        out['error'] = f'messages lost: {lost}; no delivery figure'
        print(f'bench_delivery: {out["error"]}', file=sys.stderr, flush=True)
    else:
        tick = by['unmatched']['cpu_per_tick_us_by_process'][0]
        out['tick_and_publish_us'] = tick
        out['delivery_other_process_us'] = round(
            by['other_process']['cpu_per_tick_us'] - by['unmatched']['cpu_per_tick_us'], 1)
        out['delivery_same_process_us'] = round(by['same_process']['cpu_per_tick_us'] - tick, 1)
        other, same = out['delivery_other_process_us'], out['delivery_same_process_us']
        print(f'one delivery costs {other} us of CPU to another process, {same} us within one '
              f'(the tick and publish before it: {tick} us)', flush=True)
    if args.json:
        print(json.dumps(out))
    if lost:
        sys.exit(1)


if __name__ == '__main__':
    main()
