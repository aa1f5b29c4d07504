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
Stale Fast DDS shared-memory ports of one ROS domain, removed before a run takes the domain.

Fast DDS's shared-memory transport keeps a port per listening locator in ``/dev/shm``
(``fastdds_port<N>``, its lock files ``fastdds_port<N>_el``/``_sl`` held while the listener
lives, and the semaphore ``sem.fastdds_port<N>_mutex``); ``N`` is the locator's port number,
``7400 + 250 * domain + offset`` with Fast DDS's default port mapping. A SIGKILLed process
leaves its ports behind, possibly half-written, and a later participant that reopens such a
port can crash inside Fast DDS (eProsima/Fast-DDS#6501: ``open_port_internal`` segfaults in
``check_sanity`` on a stale segment). Seen here as a node dying of SIGSEGV while it created its
first endpoints, on a domain that earlier runs had used.

:func:`clear_domain` removes the domain's ports that no live listener holds -- no lock file,
or lock files no process has locked (:func:`_locked`, the test ``fastdds shm clean`` uses) --
with their lock files and semaphore. A listener's port stays; a process that still has a removed
port mapped keeps its mapping (POSIX shared memory). The domain lease calls it
(:func:`~resilient_mas_ros.domain_lease.try_lease`): while a run holds the lease no other run
on this machine uses the domain, so nothing of anyone else's is touched. No ROS import.
"""
import fcntl
import os
from pathlib import Path
import re

SHM_DIR = Path('/dev/shm')
PORT_BASE, DOMAIN_GAIN = 7400, 250
_PORT = re.compile(r'fastdds_port(\d+)')


def domain_ports(domain):
    """Return the range of Fast DDS port numbers of ``domain`` (default port mapping)."""
    first = PORT_BASE + DOMAIN_GAIN * int(domain)
    return range(first, first + DOMAIN_GAIN)


def _locked(path):
    """Return True if some process holds a lock on the file ``path`` (Fast DDS's own test)."""
    try:
        with open(path, 'ab') as fh:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        return False
    except OSError:
        return True


def clear_domain(domain, shm_dir=SHM_DIR):
    """
    Remove the stale shared-memory ports of ``domain`` in ``shm_dir``; return how many.

    Never raises: a file that cannot be read or removed is left as it is.
    """
    ports = domain_ports(domain)
    try:
        names = set(os.listdir(shm_dir))
    except OSError:
        return 0
    removed = 0
    for name in names:
        m = _PORT.fullmatch(name)
        if not m or int(m.group(1)) not in ports:
            continue
        locks = [Path(shm_dir) / f'{name}{s}' for s in ('_el', '_sl') if f'{name}{s}' in names]
        if any(_locked(p) for p in locks):
            continue                                # a live listener's port
        for p in [Path(shm_dir) / name, *locks, Path(shm_dir) / f'sem.{name}_mutex']:
            try:
                p.unlink()
            except OSError:
                pass
        removed += 1
    return removed
