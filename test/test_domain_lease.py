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
ROS domain leases (resilient_mas_ros.domain_lease): one domain, one process, machine-wide.

Real processes hold the leases (flock is per open file, so a second process is what counts).
"""
import signal
import subprocess
import sys

import pytest
from resilient_mas_ros.domain_lease import lease_domain, LOCK_DIR, MAX_DOMAIN, try_lease

HOLD = ('import sys; from resilient_mas_ros.domain_lease import try_lease; '
        'lease = try_lease(int(sys.argv[1]), sys.argv[2]); '
        'print(lease.domain if lease else "none", flush=True); sys.stdin.read()')


def _holder(domain, lock_dir):
    p = subprocess.Popen([sys.executable, '-c', HOLD, str(domain), str(lock_dir)],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    return p, p.stdout.readline().strip()


def test_a_domain_held_by_another_process_is_skipped_until_it_exits(tmp_path):
    other, said = _holder(42, tmp_path)
    try:
        assert said == '42'
        assert try_lease(42, tmp_path) is None
        with lease_domain([42, 43], tmp_path) as lease:
            assert lease.domain == 43 and lease.held
            # and the other way round: the other process cannot take 43 meanwhile
            third, said3 = _holder(43, tmp_path)
            third.communicate('')
            assert said3 == 'none'
        assert not lease.held
        # killed outright, the holder leaves nothing behind: the kernel drops its lock
        other.send_signal(signal.SIGKILL)
        other.wait(timeout=10)
        lease = try_lease(42, tmp_path)
        assert lease is not None and lease.domain == 42
        lease.release()
        lease.release()   # idempotent
    finally:
        if other.poll() is None:
            other.kill()
        other.communicate()


def test_one_process_cannot_lease_a_domain_twice(tmp_path):
    first = try_lease(7, tmp_path)
    assert first is not None and try_lease(7, tmp_path) is None
    first.release()
    assert try_lease(7, tmp_path) is not None


def test_bad_domains_and_exhaustion_have_clear_errors(tmp_path):
    for bad in (-1, MAX_DOMAIN + 1, 233):
        with pytest.raises(ValueError, match=f'ROS domain must be 0..{MAX_DOMAIN}'):
            try_lease(bad, tmp_path)
    held = [try_lease(d, tmp_path) for d in (1, 2)]
    with pytest.raises(RuntimeError, match='all 2 candidate ROS domains are held by other '
                       'processes'):
        lease_domain([1, 2], tmp_path)
    for h in held:
        h.release()


def test_the_suite_holds_the_domain_of_a_process_test(ros_env):
    """ros_env (test/conftest.py) leases its domain in the machine-wide lock directory."""
    dom = int(ros_env['ROS_DOMAIN_ID'])
    assert 1 <= dom <= MAX_DOMAIN
    other, said = _holder(dom, LOCK_DIR)
    other.communicate('')
    assert said == 'none', f'another process could take domain {dom} of the running test'


def test_the_lock_folder_is_shared_and_an_unusable_one_is_one_clear_error(tmp_path):
    shared = tmp_path / 'new' / 'leases'
    with try_lease(3, shared) as lease:
        assert lease.held
    # every user leases there (mode 1777, as /tmp), whoever made it first
    assert shared.stat().st_mode & 0o7777 == 0o1777
    blocked = tmp_path / 'a_file'
    blocked.write_text('not a folder\n')
    with pytest.raises(RuntimeError, match=r'cannot lease ROS domain 3: .*a_file: the lock '
                                           'folder of the domain leases'):
        try_lease(3, blocked)


def test_a_lease_removes_the_domains_stale_shared_memory_ports_only(tmp_path):
    """Stale Fast DDS ports of the domain go; a live listener's and other domains' stay."""
    import fcntl

    from resilient_mas_ros.shm_ports import clear_domain, domain_ports

    ports = domain_ports(7)
    assert (ports.start, ports.stop) == (7400 + 7 * 250, 7400 + 8 * 250)
    mine = [f'fastdds_port{ports.start + k}' for k in (11, 13, 15)]
    other = f'fastdds_port{ports.stop + 11}'              # domain 8
    for name in mine + [other]:
        (tmp_path / name).write_bytes(b'\0' * 64)
        (tmp_path / f'sem.{name}_mutex').write_bytes(b'')
    (tmp_path / f'{mine[1]}_el').write_bytes(b'')         # a lock file nobody holds: stale
    (tmp_path / f'{mine[2]}_el').write_bytes(b'')         # held: a live listener
    with open(tmp_path / f'{mine[2]}_el', 'rb') as held:
        fcntl.flock(held, fcntl.LOCK_SH)   # flock: the check's own open file conflicts with it
        assert clear_domain(7, tmp_path) == 2
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted([mine[2], f'{mine[2]}_el', f'sem.{mine[2]}_mutex', other,
                           f'sem.{other}_mutex'])
    assert clear_domain(7, tmp_path / 'missing') == 0
