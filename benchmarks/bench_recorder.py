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

r"""
Recorder throughput: the highest JointState rate it records without losing a message.

For each rate, starts a fresh recorder process and the test publisher (reliable, deep
history, bursts from a timer), stops the recorder with SIGINT and counts the messages in the
file. Prints a table (rate, sent, recorded, lost, recorder CPU) and the highest zero-loss rate.
A rate the publisher itself cannot sustain on this machine is marked (the loss figure is then
still exact, but the rate was not reached).

Usage::

    AMENT_PREFIX_PATH=.venv PYTHONPATH=. .venv/bin/python benchmarks/bench_recorder.py \
        --rates 2000 5000 10000 15000 --duration 5
"""
import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))

from resilient_mas_ros.recording.mcap_io import RecordingReader  # noqa: E402
from ros_procs import cpu_seconds  # noqa: E402

PUBLISHER = ROOT / 'test' / 'helpers' / 'pub_joint_states.py'
TOPIC = '/bench/joint_states'


def one_rate(rate, duration, env, tmp, source_timestamps=False):
    out = Path(tmp) / f'bench_{rate}.mcap'
    rec = subprocess.Popen(
        [sys.executable, '-m', 'resilient_mas_ros.nodes.recorder', '--ros-args',
         '-p', f'output:={out}', '-p', f'topics:=[{TOPIC}]',
         '-p', f'source_timestamps:={"true" if source_timestamps else "false"}'],
        env=env, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        count = int(rate * duration)
        cpu0 = cpu_seconds(rec.pid)
        pub = subprocess.run(
            [sys.executable, str(PUBLISHER), '--js', TOPIC, '--js-rate', str(rate),
             '--js-count', str(count), '--burst', str(max(1, rate // 100)),
             '--wait-timeout', '30'],
            env=env, cwd=ROOT, capture_output=True, text=True, timeout=duration * 5 + 60)
        cpu1 = cpu_seconds(rec.pid)
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=60)
        if pub.returncode != 0:
            # a reliable writer whose reader falls behind blocks, then fails to publish
            last = (pub.stderr.strip().splitlines() or ['?'])[-1]
            return {'rate': rate, 'failed': f'publisher failed: {last[:60]}'}
        report = json.loads(pub.stdout.strip().splitlines()[-1])
        sent, elapsed = report['sent'][TOPIC], report['elapsed']
        got = RecordingReader(out).summary().topics[TOPIC].count
        return {'rate': rate, 'sent': sent, 'recorded': got, 'lost': sent - got,
                'achieved': sent / elapsed, 'cpu': (cpu1 - cpu0) / elapsed}
    finally:
        if rec.poll() is None:
            rec.kill()
            rec.wait()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('--rates', type=int, nargs='+', default=[1000, 2000, 5000, 10000, 15000])
    ap.add_argument('--duration', type=float, default=5.0, help='seconds per rate')
    ap.add_argument('--domain', type=int, default=187, help='ROS_DOMAIN_ID (150..200)')
    ap.add_argument('--source-timestamps', action='store_true',
                    help='recorder with source_timestamps:=true (slower executor)')
    args = ap.parse_args(argv)
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONPATH=str(ROOT),
               AMENT_PREFIX_PATH=os.environ.get('AMENT_PREFIX_PATH') or sys.prefix)
    print(f'{"rate/s":>8} {"achieved/s":>10} {"sent":>8} {"recorded":>9} {"lost":>6} '
          f'{"rec CPU":>8}', flush=True)
    best = None
    with tempfile.TemporaryDirectory() as tmp:
        for rate in args.rates:
            r = one_rate(rate, args.duration, env, tmp, args.source_timestamps)
            if 'failed' in r:
                print(f'{rate:>8}  {r["failed"]}', flush=True)
                continue
            short = ' (publisher could not sustain the rate)' if r['achieved'] < 0.95 * rate \
                else ''
            print(f'{r["rate"]:>8} {r["achieved"]:>10.0f} {r["sent"]:>8} {r["recorded"]:>9} '
                  f'{r["lost"]:>6} {100 * r["cpu"]:>7.0f}%{short}', flush=True)
            if r['lost'] == 0:
                best = max(best or 0, r['achieved'])
    print(f'highest sustained rate without loss: {best:.0f} msg/s' if best else
          'every rate lost messages')
    return 0


if __name__ == '__main__':
    sys.exit(main())
