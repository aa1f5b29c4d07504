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
Age of the first sample a late ``ros2 topic echo`` gets, on every state stream of a run.

For each trial: the paper Theorem 4 team in realtime (100 Hz, monitor included), and once the
run is ``--into`` steps under way a reader with echo's QoS (it adopts the publishers'
reliability and durability, depth 10) subscribes to every state stream of follower 1, the
leader's and the index (test/echo_probe.py). Prints, per stream, the wall-clock age of the
first sample it got (receive time - header stamp; the stamp is the step's time start + k dt,
and a step's samples go out at most one step early, so an age can be slightly negative), the
message-lost events, and how many first samples were history (published before the echo
subscribed). ``--checkout DIR`` runs the nodes of another checkout (e.g. one before the QoS
change) for comparison.

Usage::

    .venv/bin/python benchmarks/bench_echo.py --trials 5
"""
import argparse
import json
import os
from pathlib import Path
import statistics
import sys
import tempfile

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))

from echo_probe import EchoProbe  # noqa: E402
from ros_peer import Peer  # noqa: E402
from ros_procs import Procs, start_team, wait_until  # noqa: E402


def trial(domain, into, checkout):
    from std_msgs.msg import String

    from resilient_mas_ros import topics
    from resilient_mas_ros.nodes import qos

    env = dict(os.environ)
    env.update({'ROS_DOMAIN_ID': str(domain), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp', 'PYTHONUNBUFFERED': '1',
                'AMENT_PREFIX_PATH': env.get('AMENT_PREFIX_PATH') or sys.prefix})
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                           'RMW_IMPLEMENTATION')})
    with tempfile.TemporaryDirectory() as tmp:
        procs = Procs(env, Path(tmp) / 'logs')
        if checkout:
            procs.cwd = Path(checkout).resolve()
        peer = Peer('echo_bench')
        try:
            start = {}
            peer.node.create_subscription(String, topics.START,
                                          lambda m: start.update(json.loads(m.data)),
                                          qos.LATCHED_QOS)
            start_team(procs, 'config/paper_theorem4.yaml', 'realtime', 10.0, monitor=True)
            wait_until(lambda: start, 120, 'the start signal', peer.spin_some)
            streams = topics.run_streams([1]) + [topics.MONITOR_INDEX]
            probe = EchoProbe(peer.node, streams, start['start_ns'], start['dt_ns'])
            wait_until(lambda: all(probe.latest.get(t, -1) >= into for t in streams), 60,
                       f'step {into} on every stream', peer.spin_some)
            probe.attach()
            wait_until(lambda: all(len(probe.steps.get(t, ())) >= 50 for t in streams), 60,
                       '50 echoed samples on every stream', peer.spin_some)
            return {'age_ms': {t: a / 1e6 for t, a in probe.first_age_ns.items()},
                    'lost': dict(probe.lost), 'history_first': len(probe.stale_first())}
        finally:
            procs.stop_all()
            peer.close()


def main():
    ap = argparse.ArgumentParser(description=__doc__.strip().split('\n')[0])
    ap.add_argument('--trials', type=int, default=5)
    ap.add_argument('--into', type=int, default=150, help='steps into the run (100 Hz)')
    ap.add_argument('--domain', type=int, default=151)
    ap.add_argument('--checkout', default='', help='run the nodes of this checkout')
    a = ap.parse_args()
    runs = []
    for i in range(a.trials):
        r = trial(a.domain + i, a.into, a.checkout)
        runs.append(r)
        print(f'trial {i + 1}/{a.trials}: max first-sample age '
              f'{max(r["age_ms"].values()):.1f} ms, lost {r["lost"]}, '
              f'{r["history_first"]} of {len(r["age_ms"])} first samples were history',
              flush=True)
    ages = [v for r in runs for v in r['age_ms'].values()]
    print(json.dumps({'trials': a.trials, 'streams': len(runs[0]['age_ms']),
                      'age_ms_median': round(statistics.median(ages), 1),
                      'age_ms_max': round(max(ages), 1),
                      'lost_events': sum(sum(r['lost'].values()) for r in runs),
                      'history_first': sum(r['history_first'] for r in runs)}))


if __name__ == '__main__':
    main()
