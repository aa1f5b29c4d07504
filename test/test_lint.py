"""Lint as tests: flake8 (99 columns, setup.cfg) over the package, tests, benchmarks."""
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
