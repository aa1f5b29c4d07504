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

"""The suite's native watchdog (test/conftest.py) ends a test that blocks in C with the GIL."""
import os
import subprocess
import sys

from paths import ROOT

HANGS = """
import ctypes
import pytest


@pytest.mark.timeout(1)
def test_hangs_in_c_holding_the_interpreter_lock():
    libc = ctypes.PyDLL(None)                  # its calls keep the interpreter lock
    mutex = ctypes.create_string_buffer(64)    # zeros: a default pthread mutex
    libc.pthread_mutex_lock(mutex)
    libc.pthread_mutex_lock(mutex)             # waits for itself (a futex wait: no EINTR)
"""

USES_THE_SUITES_CONFTEST = f"""
import importlib.util

_spec = importlib.util.spec_from_file_location(
    'suite_conftest', {str(ROOT / 'test' / 'conftest.py')!r})
_suite = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_suite)
pytest_runtest_protocol = _suite.pytest_runtest_protocol
"""


def test_a_test_blocked_in_c_ends_with_its_stacks(tmp_path):
    """pytest-timeout's signal cannot interrupt it; the native watchdog ends it, stacks kept."""
    (tmp_path / 'test_hangs.py').write_text(HANGS)
    (tmp_path / 'conftest.py').write_text(USES_THE_SUITES_CONFTEST)
    env = dict(os.environ, RESILIENT_MAS_WATCHDOG_DIR=str(tmp_path / 'watchdog'),
               RESILIENT_MAS_WATCHDOG_GRACE_S='1', PYTHONPATH=str(ROOT / 'test'))
    env.pop('PYTEST_XDIST_WORKER', None)      # the inner pytest is no worker of ours
    res = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          '-p', 'no:xdist', '--rootdir', str(tmp_path), str(tmp_path)],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode != 0, res.stdout[-2000:]
    dump = (tmp_path / 'watchdog' / 'main.txt').read_text()
    assert 'native watchdog: test_hangs.py::test_hangs_in_c_holding_the_interpreter_lock' \
        in dump, dump
    assert 'test_hangs_in_c_holding_the_interpreter_lock' in dump.split('its threads:')[1], dump
