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
Benchmark: how long a newcomer on the domain holds up what a process receives.

A receiver reads two 100 Hz streams (``/stall_a``, ``/stall_b``, JointState, the team's state
QoS) from two publisher processes, as a follower reads its in-neighbour and its leader, and
records for every sample its step stamp, its DDS source time and its reception time. For
``--duration`` s nothing else happens (the control phase); then for ``--duration`` s a
joiner process creates a participant every ``--join-every`` s, with one node that publishes on
``/stall_a`` for ``--join-life`` s, and destroys it (a live viewer, ``ros2 topic echo`` or a
restarted node does the same to a team). A *stall* is a stretch in which samples of both
streams arrived more than ``--late`` s (default 0.1 s, a realtime follower's stale period)
after they were written, while their publishers were on time: the receiver held them.

Fast DDS 3.2 (the wheels here) explains it: a participant that discovers a newcomer's endpoint
checks that the newcomer's shared-memory port is reachable, and opening that port runs the
port's health check, which sleeps ``healthy_check_timeout_ms / 3`` = 333 ms when the port's
listener looks idle at that moment -- inside the discovery thread, holding the discovery (PDP)
mutex -- while every shared-memory receive thread of the participant waits for that mutex in
``PDP::assert_remote_participant_liveliness`` (once per received message). ``--stacks`` takes
the receiver's native stacks (eu-stack, from elfutils, when installed) at each stall and
prints the Fast DDS frames of those threads. rmw_fastrtps adds its own shared-memory transport
(default settings) in ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, so the timeout is not the
profile's to change there.

``--json`` prints one object as the last line. Exit 0 whatever it finds (this measures the
middleware; nothing here is the project's code).

Usage: python benchmarks/bench_join_stall.py [--duration 60] [--join-every 0.7]
[--join-life 0.3] [--late 0.1] [--stacks] [--domain D] [--json]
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
TOPICS = ('/stall_a', '/stall_b')
PERIOD_NS = 10_000_000

# the Fast DDS frames that tell the stall's threads apart
FRAMES = re.compile(r'eprosima::fastdds::(?:rtps|dds)::(?:detail::)?([A-Za-z_:]+)\(')
NAMED = ('open_port_internal', 'assert_remote_participant_liveliness')


def _qos():
    from resilient_mas_ros.nodes.qos import STATE_QOS
    return STATE_QOS


def publisher(topic, seconds):
    """Publish a JointState on ``topic`` every 10 ms, stamped with its step's due time."""
    import rclpy
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node('stall_pub_' + topic.strip('/'))
    pub = node.create_publisher(JointState, topic, _qos())
    deadline = time.monotonic() + 30
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    start, k = time.time_ns(), 0
    while time.time_ns() < start + int(seconds * 1e9):
        due = start + k * PERIOD_NS
        gap = due - time.time_ns()
        if gap > 0:
            time.sleep(gap * 1e-9)
        msg = JointState(position=[0.0, 1.0])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(due, 10 ** 9)
        pub.publish(msg)
        k += 1
    rclpy.shutdown()


def joiner(seconds, every, life, out):
    """Create and destroy a participant publishing on /stall_a; write the join times."""
    import rclpy
    from sensor_msgs.msg import JointState
    joins, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        t0 = time.monotonic()
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        joins.append(time.time_ns())
        node = rclpy.create_node('stall_joiner', context=ctx)
        pub = node.create_publisher(JointState, TOPICS[0], _qos())
        while time.monotonic() < t0 + life:
            pub.publish(JointState(position=[0.0, 0.0]))
            time.sleep(0.01)
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        time.sleep(max(0.0, t0 + every - time.monotonic()))
    Path(out).write_text(json.dumps(joins))


def receiver(seconds, late_s, stacks, out):
    """Take both streams every 5 ms; keep each sample's times; stacks at a stall if asked."""
    import rclpy
    from sensor_msgs.msg import JointState
    from resilient_mas_ros.recording.cdr import cdr_joint_state
    rclpy.init()
    node = rclpy.create_node('stall_receiver')
    subs = [node.create_subscription(JointState, t, lambda m: None, _qos(), raw=True)
            for t in TOPICS]
    samples, taken = [], []
    last, quiet_since, end = None, None, time.monotonic() + seconds
    while time.monotonic() < end:
        got = False
        for i, s in enumerate(subs):
            with s.handle:
                while (m := s.handle.take_message(s.msg_type, True)) is not None:
                    info = m[1]
                    samples.append((i, cdr_joint_state(m[0]).stamp_ns, info['source_timestamp'],
                                    info['received_timestamp']))
                    got = True
        now = time.monotonic()
        if got:
            last, quiet_since = now, None
        elif last is not None and now - last > late_s and quiet_since is None:
            quiet_since = now
            if stacks and shutil.which('eu-stack'):
                txt = subprocess.run(['eu-stack', '-p', str(os.getpid())], capture_output=True,
                                     text=True, timeout=30).stdout
                frames = _named_frames(txt)
                if frames:   # (the stall may be over by the time the stacks are taken)
                    taken.append(frames)
        time.sleep(0.005)
    rclpy.shutdown()
    Path(out).write_text(json.dumps({'samples': samples, 'stacks': taken}))


def _named_frames(text):
    """Return [[Fast DDS frames]] of the threads of an eu-stack dump in a NAMED frame."""
    threads = []
    for block in re.split(r'\n(?=TID )', text):
        frames = FRAMES.findall(block)
        if any(n in f for f in frames for n in NAMED):
            threads.append(frames[:12])
    return threads


def stalls(samples, joins, late_ns):
    """
    Return the stalls: stretches where samples of both streams came ``late_ns`` after writing.

    Samples of the joiner (on /stall_a, not stamped with a step) are told apart by their stamp
    (0). Each stall: start (reception time of its first late sample), the longest write-to-
    reception delay, the longest step-to-write delay of the two publishers then, and the time
    since the last join (None in the control phase).
    """
    late = sorted((rcv, rcv - src, src - st, i) for i, st, src, rcv in samples
                  if st > 0 and src > 0 and rcv - src > late_ns)
    groups = []
    for rcv, transit, send, i in late:
        if groups and rcv - groups[-1]['end'] < 2 * PERIOD_NS:
            g = groups[-1]
            g['end'] = rcv
            g['delay_ns'] = max(g['delay_ns'], transit)
            g['send_ns'] = max(g['send_ns'], send)
            g['streams'].add(i)
        else:
            groups.append({'start': rcv, 'end': rcv, 'delay_ns': transit, 'send_ns': send,
                           'streams': {i}})
    out = []
    for g in groups:
        if len(g['streams']) < 2:   # one stream only: not the receiver's
            continue
        before = [g['start'] - j for j in joins if j <= g['start']]
        out.append({'delay_s': round(g['delay_ns'] * 1e-9, 3),
                    'publisher_late_s': round(g['send_ns'] * 1e-9, 3),
                    'after_join_s': round(min(before) * 1e-9, 3) if before else None})
    return out


def run(duration, every, life, late, stacks, domain):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    from resilient_mas_ros.fastdds_profile import use_team_profile
    use_team_profile(env)   # as every process of a team
    tmp = Path(tempfile.mkdtemp(prefix='bench_join_stall_'))
    me = [sys.executable, str(Path(__file__).resolve()), '--role']
    total = 2 * duration
    recv = subprocess.Popen(me + ['receiver', str(total + 5), str(late), str(int(stacks)),
                                  str(tmp / 'recv.json')], env=env)
    time.sleep(1.0)
    pubs = [subprocess.Popen(me + ['publisher', t, str(total)], env=env) for t in TOPICS]
    time.sleep(duration)   # the control phase: nothing joins
    join = subprocess.Popen(me + ['joiner', str(duration - 1), str(every), str(life),
                                  str(tmp / 'joins.json')], env=env)
    start = time.monotonic()
    for p in pubs + [join, recv]:
        while p.poll() is None:
            if sys.stderr.isatty():
                print(f'\rjoin phase {time.monotonic() - start:.0f} of {duration:g} s',
                      end='', file=sys.stderr, flush=True)
            time.sleep(1.0)
    if sys.stderr.isatty():
        print(file=sys.stderr)
    data = json.loads((tmp / 'recv.json').read_text())
    joins = json.loads((tmp / 'joins.json').read_text())
    shutil.rmtree(tmp, ignore_errors=True)
    found = stalls(data['samples'], joins, int(late * 1e9))
    control = [s for s in found if s['after_join_s'] is None]
    joined = [s for s in found if s['after_join_s'] is not None]
    delays = sorted(s['delay_s'] for s in joined)
    return {'duration_s': duration, 'join_every_s': every, 'join_life_s': life,
            'late_s': late, 'samples': len(data['samples']), 'joins': len(joins),
            'stalls_control': len(control), 'stalls_with_joins': len(joined),
            'stall_delay_s': {'min': delays[0], 'median': delays[len(delays) // 2],
                              'max': delays[-1]} if delays else None,
            'stalls': found, 'stacks': data['stacks'],
            'load_average': [round(x, 2) for x in os.getloadavg()]}


def main(argv=None):
    if argv is None and len(sys.argv) > 2 and sys.argv[1] == '--role':
        sys.path.insert(0, str(ROOT))
        role, args = sys.argv[2], sys.argv[3:]
        if role == 'publisher':
            publisher(args[0], float(args[1]))
        elif role == 'joiner':
            joiner(float(args[0]), float(args[1]), float(args[2]), args[3])
        else:
            receiver(float(args[0]), float(args[1]), args[2] == '1', args[3])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--duration', type=float, default=60.0,
                    help='s of each phase: without joins, then with them (default 60)')
    ap.add_argument('--join-every', type=float, default=0.7, help='s between joins')
    ap.add_argument('--join-life', type=float, default=0.3, help='s a joiner lives')
    ap.add_argument('--late', type=float, default=0.1,
                    help='s after its write that a sample is held (default 0.1)')
    ap.add_argument('--stacks', action='store_true',
                    help="the receiver's native stacks at each stall (needs eu-stack)")
    ap.add_argument('--domain', type=int, default=None,
                    help='ROS domain (default: one leased for the run)')
    ap.add_argument('--json', action='store_true')
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from resilient_mas_ros.domain_lease import lease_domain, MAX_DOMAIN
    args = (a.duration, a.join_every, a.join_life, a.late, a.stacks)
    if a.domain is None:
        with lease_domain(range(MAX_DOMAIN, 0, -1)) as lease:
            res = run(*args, lease.domain)
    else:
        res = run(*args, a.domain)
    print(f'{res["samples"]} samples; control phase ({a.duration:g} s, no joins): '
          f'{res["stalls_control"]} stalls; join phase: {res["joins"]} joins, '
          f'{res["stalls_with_joins"]} stalls', end='')
    d = res['stall_delay_s']
    print(f', samples held {d["min"]:.3f}-{d["max"]:.3f} s (median {d["median"]:.3f})'
          if d else '')
    for threads in res['stacks']:
        for frames in threads:
            print('    ' + ' <- '.join(frames[:5]))
    if a.json:
        print(json.dumps(res))
    return 0


if __name__ == '__main__':
    sys.exit(main())
