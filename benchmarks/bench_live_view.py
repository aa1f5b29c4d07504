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
What the live view costs the team: a realtime run with and without it, 5 clients connected.

The team of paper_theorem4 (4 followers, one per process) in realtime for ``--duration`` s, as
``benchmarks/bench_distributed.py`` runs it, alternately without and with the live view
(``resilient_mas_ros.nodes.live_view``, in the run's processes) and ``--clients`` Foxglove
protocol clients (test/foxglove_client.py, in one process of their own, each subscribed to
every channel). Per run: the followers' missed periods and p99 period error, the CPU ms per
step of the run's processes (the live view's own share too) and the messages the clients got.

    python benchmarks/bench_live_view.py [--duration 20] [--clients 5] [--reps 2] [--json]
"""
import argparse
import json
from pathlib import Path
import signal
import socket
import subprocess
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import bench_distributed as bd  # noqa: E402

SCENARIO = 'config/paper_theorem4.yaml'


def clients_only(url, n):
    """Connect ``n`` clients, subscribe each to every channel, count messages to the end."""
    sys.path.insert(0, str(bd.ROOT / 'test'))
    from foxglove_client import FoxgloveClient
    clients = [FoxgloveClient(url, timeout=120) for _ in range(n)]
    for c in clients:
        c.wait_for('the team channels', lambda c=c: len(c.channels) >= 10, 120)
        c.subscribe(*sorted(c.channels))
    stop = []
    signal.signal(signal.SIGTERM, lambda *a: stop.append(1))
    print('subscribed', flush=True)
    try:
        while not stop:
            for c in clients:
                c.pump(0.02)
    except AssertionError:   # the server closed the connections: the run is over
        pass
    got = [sum(len(v) for v in c.messages.values()) for c in clients]
    print(json.dumps({'messages_per_client': got}), flush=True)


def _port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def one_run(tmp, name, duration, clients):
    """One realtime run; with ``clients`` > 0 the live view and that many clients too."""
    orig, held = bd.start_team, {}

    def start_team(procs, *a, **kw):
        port = _port()
        procs.start('live_view', [sys.executable, '-m', 'resilient_mas_ros.nodes.live_view',
                                  '--ros-args', '-p', f'port:={port}'])
        started = orig(procs, *a, **kw)
        # the clients subscribe to every channel once the team's topics are up (its start)
        held['clients'] = subprocess.Popen(
            [sys.executable, __file__, '--clients-only', f'ws://127.0.0.1:{port}',
             str(clients)], stdout=subprocess.PIPE, text=True)
        assert held['clients'].stdout.readline().strip() == 'subscribed', \
            'the clients did not subscribe'
        return started

    if clients:
        bd.start_team = start_team
    try:
        traj, log, _, _ = bd.run(tmp, name, SCENARIO, 'realtime', duration)
    finally:
        bd.start_team = orig
    rate = len(next(iter(traj.values()))['x']) / duration
    figures = bd.periods(traj, round(rate))
    figures.update(bd.cpu_per_step(bd.leader_elapsed(log), len(next(iter(traj.values()))['x'])))
    if clients:
        p = held['clients']
        p.send_signal(signal.SIGTERM)
        out, _ = p.communicate(timeout=60)
        figures.update(json.loads(out.strip().splitlines()[-1]))
    return figures


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=20.0)
    ap.add_argument('--clients', type=int, default=5)
    ap.add_argument('--reps', type=int, default=2)
    ap.add_argument('--json', action='store_true')
    ap.add_argument('--clients-only', nargs=2, metavar=('URL', 'N'), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.clients_only:
        return clients_only(args.clients_only[0], int(args.clients_only[1]))
    cases = []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.reps):
            for clients in (0, args.clients):
                name = f'{"live" if clients else "plain"}_{r}'
                t0 = time.monotonic()
                figures = one_run(tmp, name, args.duration, clients)
                figures.update(case=name, live_view=bool(clients), clients=clients,
                               wall_s=round(time.monotonic() - t0, 1))
                cases.append(figures)
                lv = figures.get('cpu_us_per_step_by_process', {}).get('live_view')
                print(f'{name}: missed {figures["missed_periods"]} '
                      f'({100 * figures["missed_fraction"]:.3f} %), p99 period error '
                      f'{figures["p99_period_error_ms"]} ms, CPU '
                      f'{figures.get("cpu_ms_per_step_all_processes")} ms per step'
                      + (f' (live view {lv} us)' if lv is not None else '')
                      + (f', messages per client {figures["messages_per_client"]}'
                         if clients else ''), file=sys.stderr, flush=True)
    if args.json:
        print(json.dumps({'duration_s': args.duration, 'cases': cases}))


if __name__ == '__main__':
    main()
