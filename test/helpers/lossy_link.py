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
A userspace Ethernet link with random loss and a fixed delay between two interfaces.

Usage: lossy_link.py IF_A IF_B [--loss P] [--delay S] [--seed N]

Forwards every frame received on IF_A to IF_B and back (raw AF_PACKET sockets, Linux, root),
dropping each with probability P and holding the others S seconds. Stands in for netem, which
this kernel lacks (tc qdisc ... netem: no such module). Run it inside the network namespace that
holds both interfaces (test/netns.py does). A UDP/IPv4 checksum left for the NIC to finish
(veth offload) is cleared (0 = no checksum, valid for UDP over IPv4), since the frame leaves
through a raw socket that finishes nothing. On SIGTERM or SIGINT it prints one JSON line
{"forwarded": n, "dropped": n} and exits 0.
"""
import argparse
import heapq
import json
import random
import select
import signal
import socket
import sys
import time

ETH_P_ALL = 0x0003
PACKET_OUTGOING = 4


def open_raw(ifname):
    s = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    s.bind((ifname, 0))
    s.setblocking(False)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    return s


def clear_udp_checksum(frame):
    """Return the frame with its UDP/IPv4 checksum zeroed (first fragment only), else as is."""
    if len(frame) < 34 or frame[12:14] != b'\x08\x00':
        return frame
    ihl = (frame[14] & 0x0F) * 4
    if frame[23] != 17 or int.from_bytes(frame[20:22], 'big') & 0x1FFF:
        return frame
    off = 14 + ihl + 6
    if len(frame) < off + 2:
        return frame
    b = bytearray(frame)
    b[off:off + 2] = b'\x00\x00'
    return bytes(b)


class Stop(Exception):
    pass


def _stop(signum, frame):
    raise Stop()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument('if_a')
    ap.add_argument('if_b')
    ap.add_argument('--loss', type=float, default=0.0)
    ap.add_argument('--delay', type=float, default=0.0)
    ap.add_argument('--seed', type=int, default=1)
    a = ap.parse_args(argv)
    if not 0.0 <= a.loss < 1.0 or a.delay < 0:
        ap.error('need 0 <= --loss < 1 and --delay >= 0')
    rng = random.Random(a.seed)
    sa, sb = open_raw(a.if_a), open_raw(a.if_b)
    other = {sa.fileno(): sb, sb.fileno(): sa}
    socks = [sa, sb]
    queue = []   # (due, seq, out socket, frame)
    seq = forwarded = dropped = 0
    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    print(f'lossy_link: {a.if_a} <-> {a.if_b}, loss {a.loss:g}, delay {a.delay:g} s',
          flush=True)
    try:
        while True:
            now = time.monotonic()
            while queue and queue[0][0] <= now:
                _, _, out, frame = heapq.heappop(queue)
                try:
                    out.send(frame)
                    forwarded += 1
                except OSError:
                    dropped += 1   # e.g. a frame larger than the MTU of the other side
            timeout = max(0.0, queue[0][0] - now) if queue else 0.5
            ready, _, _ = select.select(socks, [], [], timeout)
            for s in ready:
                while True:
                    try:
                        frame, addr = s.recvfrom(65536)
                    except BlockingIOError:
                        break
                    if addr[2] == PACKET_OUTGOING:
                        continue   # what we (or the kernel) sent out of this interface
                    if a.loss and rng.random() < a.loss:
                        dropped += 1
                        continue
                    seq += 1
                    heapq.heappush(queue, (time.monotonic() + a.delay, seq,
                                           other[s.fileno()], clear_udp_checksum(frame)))
    except Stop:
        pass
    print(json.dumps({'forwarded': forwarded, 'dropped': dropped}), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
