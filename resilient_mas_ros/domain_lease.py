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
ROS domain ids held by one process at a time on this machine: one flock'ed file per domain.

Two runs (or test suites) on one domain mix their data; picking domains at random or from the
process id only makes that rare. A process that holds a domain's lease keeps an exclusive
``flock`` on ``LOCK_DIR/domain_<id>.lock``; another process cannot take the same domain until
the lease is released or its holder exits (the kernel drops the lock with the process, so a
crashed holder leaves nothing stale behind). Only the processes that lease see the leases:
``run_scenario.sh`` leases its domain (the one given with ``--domain`` or exported, or the random
one it picks), the test suite one per process test (test/conftest.py), which it hands to the
``run_scenario.sh`` it starts there (``RESILIENT_MAS_DOMAIN_LEASED``). Other hosts do not see
this machine's leases: there the probe for nodes on the domain is all there is. Taking a lease
removes the domain's stale Fast DDS shared-memory ports (:mod:`.shm_ports`).
"""
import errno
import fcntl
import os
from pathlib import Path

from .shm_ports import clear_domain

LOCK_DIR = Path('/tmp/resilient_mas_ros-domains')
#: set by a parent that holds the lease of the domain it hands to run_scenario.sh (a test suite)
LEASED_ENV = 'RESILIENT_MAS_DOMAIN_LEASED'
#: valid ROS_DOMAIN_IDs (with Fast DDS's default ports, 233 and above give invalid ports)
MAX_DOMAIN = 232


class DomainLease:
    """The exclusive hold of one domain id; release it (or leave the ``with`` block) when done."""

    def __init__(self, domain, fd, path):
        self.domain, self._fd, self.path = domain, fd, path

    def release(self):
        """Let other processes take the domain (idempotent)."""
        if self._fd is not None:
            os.close(self._fd)    # closing the descriptor drops the flock
            self._fd = None

    @property
    def held(self):
        return self._fd is not None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.release()

    def __repr__(self):
        return f'DomainLease({self.domain}, {"held" if self.held else "released"})'


def _lock_dir(lock_dir):
    """Return the lock folder, created shared (mode 1777, as /tmp: every user leases there)."""
    d = Path(lock_dir) if lock_dir is not None else LOCK_DIR
    if not d.is_dir():
        try:
            d.mkdir(parents=True)
            os.chmod(d, 0o1777)
        except FileExistsError:
            pass          # another process made it a moment ago
    return d


def try_lease(domain, lock_dir=None):
    """
    Return a :class:`DomainLease` of ``domain``, or None when another process holds it.

    :raises RuntimeError: the lock file cannot be made or opened (the message says where).
    """
    domain = int(domain)
    if not 0 <= domain <= MAX_DOMAIN:
        raise ValueError(f'ROS domain must be 0..{MAX_DOMAIN}, got {domain}')
    try:
        path = _lock_dir(lock_dir) / f'domain_{domain}.lock'
        try:
            fd = os.open(path, os.O_RDONLY | os.O_CREAT | os.O_CLOEXEC, 0o666)
        except PermissionError:   # another user's file in the shared folder: read it as it is
            fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    except OSError as exc:
        where = Path(lock_dir) if lock_dir is not None else LOCK_DIR
        raise RuntimeError(f'cannot lease ROS domain {domain}: {exc.strerror} ({where}: '
                           'the lock folder of the domain leases)') from exc
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as exc:
        os.close(fd)
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
            return None
        raise
    clear_domain(domain)   # what SIGKILLed runs on this domain left in /dev/shm
    return DomainLease(domain, fd, path)


def lease_domain(candidates, lock_dir=None):
    """
    Return a lease of the first of ``candidates`` that no other process holds.

    :raises RuntimeError: every candidate is held (the message says how many and where).
    """
    candidates = list(candidates)
    for dom in candidates:
        lease = try_lease(dom, lock_dir)
        if lease is not None:
            return lease
    where = Path(lock_dir) if lock_dir is not None else LOCK_DIR
    raise RuntimeError(f'all {len(candidates)} candidate ROS domains are held by other '
                       f'processes on this machine (locks in {where})')


def lease_random_domain(low=1, high=200, rng=None):
    """Return a lease of a domain in ``low..high`` that no other process holds, tried at random."""
    import random
    candidates = list(range(int(low), int(high) + 1))
    (rng or random).shuffle(candidates)
    return lease_domain(candidates)
