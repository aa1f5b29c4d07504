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
Lint as tests: flake8 (99 columns, setup.cfg) over the package, tests, benchmarks.

bash -n and shellcheck over the scripts.
"""
import shutil
import subprocess
import sys

import pytest

from ros_procs import ROOT


def test_flake8_clean():
    pytest.importorskip('flake8', reason='flake8 is installed by scripts/bootstrap.sh')
    res = subprocess.run([sys.executable, '-m', 'flake8', 'resilient_mas_ros', 'test',
                          'benchmarks', 'setup.py'], cwd=ROOT, capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


@pytest.mark.skipif(shutil.which('bash') is None, reason='no bash')
def test_shell_scripts_parse():
    """Every script in scripts/ is valid bash (bash -n)."""
    for script in sorted((ROOT / 'scripts').glob('*.sh')):
        res = subprocess.run(['bash', '-n', str(script)], capture_output=True, text=True)
        assert res.returncode == 0, f'{script.name}: {res.stderr}'


def test_mypy_clean_on_core():
    """``mypy`` finds no error in the numeric core (configuration in setup.cfg)."""
    pytest.importorskip('mypy', reason='mypy is installed by scripts/bootstrap.sh')
    res = subprocess.run([sys.executable, '-m', 'mypy', 'resilient_mas_ros/core'], cwd=ROOT,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_core_public_api_is_annotated():
    """
    Every public function and method of core/ is annotated.

    Every public function and method of core/ has annotated parameters and return type (mypy checks
    only annotated functions, so this keeps it checking the whole API).
    """
    import ast

    missing = []
    for path in sorted((ROOT / 'resilient_mas_ros' / 'core').glob('*.py')):
        def walk(body, prefix):
            for n in body:
                if isinstance(n, ast.ClassDef) and not n.name.startswith('_'):
                    walk(n.body, f'{prefix}{n.name}.')
                elif isinstance(n, ast.FunctionDef) and \
                        (not n.name.startswith('_') or n.name == '__init__'):
                    args = [a for a in n.args.args + n.args.kwonlyargs
                            if a.arg not in ('self', 'cls')]
                    bad = [a.arg for a in args if a.annotation is None]
                    if n.returns is None:
                        bad.append('return')
                    if bad:
                        missing.append(f'{path.name}:{n.lineno} {prefix}{n.name}: {bad}')
        walk(ast.parse(path.read_text()).body, '')
    assert not missing, '\n'.join(missing)


def test_shellcheck_clean():
    """``shellcheck`` (Debian's ``shellcheck``) finds nothing in scripts/ and .ci/run."""
    exe = shutil.which('shellcheck')
    if exe is None:
        pytest.skip('shellcheck is not installed (apt-get install shellcheck)')
    files = sorted(str(p.relative_to(ROOT)) for p in (ROOT / 'scripts').glob('*.sh'))
    res = subprocess.run([exe, '-x', *files, '.ci/run'], cwd=ROOT, capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stdout + res.stderr
