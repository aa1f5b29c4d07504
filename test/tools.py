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
A tool the project installs itself is required: its absence skips a test only off CI.

scripts/bootstrap.sh installs mypy, flake8, shellcheck, colcon and pymcap-cli (and
scripts/ament_lint.sh the ament linters); under ``CI=true`` a missing one fails the test that
needs it, so a broken install step can never pass as a skip. Tools that cannot be had here
(the ros2 CLI, ament_copyright, DDS security) are skipped with their reason everywhere.
"""
import os
import shutil
import sys

import pytest


def on_ci():
    """Whether this run is CI's (``CI=true``)."""
    return os.environ.get('CI', '').lower() in ('1', 'true', 'yes')


def missing(why):
    """Fail (on CI) or skip (elsewhere) with ``why``: a tool the project installs is missing."""
    if on_ci():
        pytest.fail(f'{why} (CI=true: a tool the project installs must be there)')
    pytest.skip(why)


def executable(name):
    """Return the path of ``name`` beside this interpreter or on PATH, or :func:`missing`."""
    beside = os.path.join(os.path.dirname(sys.executable), name)
    exe = beside if os.path.exists(beside) else shutil.which(name)
    if exe is None:
        missing(f'{name} is not installed (scripts/bootstrap.sh installs it from '
                'requirements.txt)')
    return exe


def module(name):
    """Import ``name`` or :func:`missing`."""
    try:
        return __import__(name)
    except ImportError:
        missing(f'{name} is not importable (scripts/bootstrap.sh installs it from '
                'requirements.txt)')
