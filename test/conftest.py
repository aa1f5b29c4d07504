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

"""Shared fixtures: ROS isolation per test, and helpers to start real processes."""
import contextlib
import itertools
import json
import os
from pathlib import Path
import sys

import pytest
from resilient_mas_ros.domain_lease import lease_domain, LEASED_ENV, MAX_DOMAIN
from resilient_mas_ros.fastdds_profile import use_team_profile

sys.path.insert(0, str(Path(__file__).resolve().parent))   # the helpers beside this file

# this process's rclpy peers join the domain with the team's Fast DDS profile, as the nodes do
# (and the processes the tests start inherit it); a profile file set for the suite stays
use_team_profile()

# Domain ids 1..232 (233+ kill the process), each held by a lease (an flock'ed file per domain,
# resilient_mas_ros/domain_lease.py) while a test uses it, so that suites running at the same
# time in several checkouts never share one. Each process walks the range from a point spread
# by its pid, so a domain just released is not the next one it takes.
_domains = itertools.count((os.getpid() * 7) % MAX_DOMAIN)


def lease_test_domain():
    """Return a :class:`DomainLease` of a domain no other process on the machine holds."""
    first = next(_domains)
    return lease_domain(1 + (first + j) % MAX_DOMAIN for j in range(MAX_DOMAIN))


@pytest.fixture
def ros_env():
    """
    Environment for child processes: a fresh ROS_DOMAIN_ID and loopback-only discovery.

    Also applied to this process, so an in-test rclpy Context uses the same domain.
    """
    lease = lease_test_domain()
    dom = lease.domain
    env = dict(os.environ)
    env.update({
        'ROS_DOMAIN_ID': str(dom),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp',
        'AMENT_PREFIX_PATH': env.get('AMENT_PREFIX_PATH') or sys.prefix,
        'PYTHONUNBUFFERED': '1',
        'PYTHONFAULTHANDLER': '1',   # a node that crashes (SIGSEGV...) logs its Python stack
        # this process holds the domain's lease for the run_scenario.sh it starts (orchestrate)
        LEASED_ENV: str(dom),
    })
    old = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                          'RMW_IMPLEMENTATION', 'AMENT_PREFIX_PATH')}
    for k in old:
        os.environ[k] = env[k]
    yield env
    for k, v in old.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
    lease.release()


@pytest.fixture
def procs(ros_env, tmp_path):
    """Named child processes on the test's domain (:class:`ros_procs.Procs`), stopped after."""
    from ros_procs import Procs
    p = Procs(ros_env, tmp_path / 'logs')
    yield p
    p.stop_all()


#: the niceness of a test that runs a team on the wall clock, and of its processes
NICE_REALTIME = -5


@pytest.fixture(autouse=True)
def _realtime_first(request):
    """
    Give the CPU to the tests that run a team on the wall clock (marker ``realtime``) first.

    The suite runs four tests at a time on two cores: a realtime team beside three others got
    less CPU than its period needs, fell behind the run clock and (rightly) reported gaps. So,
    where this worker may raise its priority (root), a realtime test and its processes run at
    niceness NICE_REALTIME (a CPU share about three times another process's), every other test
    at the niceness the suite was started with: lockstep runs, lint and in-process tests depend
    on how much CPU they get, not when. (Not the other way round, niceness 10 for the others:
    any other load on the machine at 0 then starved them, and their discovery waits timed out.)
    """
    before = os.getpriority(os.PRIO_PROCESS, 0)
    raised = os.geteuid() == 0 and request.node.get_closest_marker('realtime') is not None
    if raised:
        os.setpriority(os.PRIO_PROCESS, 0, NICE_REALTIME)
    yield
    if raised:   # back before the next test's fixtures (a module's team, say) start anything
        os.setpriority(os.PRIO_PROCESS, 0, before)


#: where a test process killed by its native watchdog leaves its threads' stacks
#: (scripts/run_tests.sh prints the files a run left)
WATCHDOG_DIR = Path(os.environ.get('RESILIENT_MAS_WATCHDOG_DIR')
                    or '/tmp/resilient_mas_ros-watchdog')
#: seconds the native watchdog waits beyond a test's own timeout (pytest-timeout goes first)
WATCHDOG_GRACE_S = float(os.environ.get('RESILIENT_MAS_WATCHDOG_GRACE_S') or 120)
_WATCHDOG = {}


def _test_timeout(item):
    """Return the test's pytest-timeout seconds (its marker, else --timeout), or None."""
    mark = item.get_closest_marker('timeout')
    if mark is not None:
        t = mark.args[0] if mark.args else mark.kwargs.get('timeout')
    else:
        t = item.config.getoption('timeout', None)
    return float(t) if t else None


@contextlib.contextmanager
def _native_watchdog(item):
    """
    Arm a native watchdog over the test: its timeout + WATCHDOG_GRACE_S, then stacks and exit.

    pytest-timeout interrupts a test from a Python signal handler (or a Python thread), which
    never runs while the main thread blocks in C holding the interpreter lock: a Fast DDS
    deadlock inside a test's own rclpy participant (seen once in a soak: its event thread and
    a receive thread each waiting for the other, the test's main thread destroying a writer)
    then hung the whole suite. faulthandler's watchdog is a C thread: it writes every thread's
    Python stack to WATCHDOG_DIR/<worker>.txt and ends the process, which pytest-xdist reports
    as the test's failure (the worker crashed); scripts/run_tests.sh then ends the run (no
    replacement worker, which would run the test again) and prints the stacks.
    """
    import faulthandler
    limit = _test_timeout(item)
    if limit is None:
        yield
        return
    fh = _WATCHDOG.get('file')
    if fh is None:
        WATCHDOG_DIR.mkdir(parents=True, exist_ok=True)
        worker = os.environ.get('PYTEST_XDIST_WORKER', 'main')
        fh = _WATCHDOG['file'] = open(WATCHDOG_DIR / f'{worker}.txt', 'w')
    fh.seek(0)
    fh.truncate()
    fh.write(f'native watchdog: {item.nodeid} ran over {limit + WATCHDOG_GRACE_S:.0f} s '
             f'(pid {os.getpid()}); its threads:\n')
    fh.flush()
    faulthandler.dump_traceback_later(limit + WATCHDOG_GRACE_S, exit=True, file=fh)
    try:
        yield
    finally:
        faulthandler.cancel_dump_traceback_later()
        fh.seek(0)
        fh.truncate()
        fh.flush()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item):
    """Run each test under its native watchdog; log its CPU with RESILIENT_MAS_TEST_CPU."""
    with _native_watchdog(item), _cpu_log(item):
        yield


@contextlib.contextmanager
def _cpu_log(item):
    """
    With RESILIENT_MAS_TEST_CPU=FILE, append each test's CPU seconds to FILE (one JSON line).

    The CPU of this worker and of the processes the test started and reaped (getrusage), so
    the suite's cost can be found per test (its wall time under load says little: the
    suite is CPU-bound on two cores).
    """
    path = os.environ.get('RESILIENT_MAS_TEST_CPU')
    if not path:
        yield
        return
    import json
    import resource
    import time

    def cpu():
        s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
            resource.RUSAGE_CHILDREN)
        return s.ru_utime + s.ru_stime, c.ru_utime + c.ru_stime

    (s0, c0), w0, start = cpu(), time.monotonic(), time.time()
    yield
    (s1, c1), w1 = cpu(), time.monotonic()
    with open(path, 'a') as fh:
        fh.write(json.dumps({'test': item.nodeid, 'self_s': round(s1 - s0, 3),
                             'children_s': round(c1 - c0, 3), 'wall_s': round(w1 - w0, 3),
                             'start': round(start, 3),
                             'worker': os.environ.get('PYTEST_XDIST_WORKER', '')})
                 + '\n')


#: the wall seconds of the suite's longer tests (test/durations.json), the order they start in
DURATIONS = Path(__file__).resolve().parent / 'durations.json'


def _shares_a_module_fixture(item):
    """Tell whether the test uses a fixture its module sets up once for all its tests."""
    info = getattr(item, '_fixtureinfo', None)
    module = item.nodeid.split('::')[0]
    for defs in (info.name2fixturedefs.values() if info else ()):
        if defs and defs[-1].scope in ('module', 'package', 'session') and \
                defs[-1].baseid == module:
            return True
    return False


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config, items):
    """
    Start the longest tests first; keep the tests that share a module's fixture together.

    scripts/run_tests.sh hands the tests to its workers a unit at a time as they run short, in
    this order (pytest-xdist ``--dist loadgroup``): with the long ones first, the workers finish
    together instead of one running a long test alone at the end (longest first, the classic
    rule of list scheduling). The tests of a module that use a fixture the module sets up once
    (a team, a recording) are one unit, run by one worker, so it is set up once. The wall
    seconds come from test/durations.json (written by test/helpers/durations.py); a test not in
    it counts as short. Only the order changes: every test still runs.
    """
    try:
        known = json.loads(DURATIONS.read_text())
    except (OSError, ValueError):
        known = {}
    unit_of, total, first = {}, {}, {}
    for k, item in enumerate(items):
        group = item.get_closest_marker('xdist_group')
        if group is None and _shares_a_module_fixture(item):
            item.add_marker(pytest.mark.xdist_group(item.nodeid.split('::')[0]))
            group = item.get_closest_marker('xdist_group')
        unit = ('group', group.args[0] if group.args else group.kwargs.get('name')) \
            if group else ('test', item.nodeid)
        unit_of[item] = unit
        total[unit] = total.get(unit, 0.0) + float(known.get(item.nodeid, 0.0))
        first.setdefault(unit, k)
    items.sort(key=lambda it: (-total[unit_of[it]], first[unit_of[it]]))
