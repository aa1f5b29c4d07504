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

"""The package builds as it would in a ROS 2 workspace (colcon), and installs what it must."""
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from ros_procs import ROOT
import tools


def test_package_xml_is_format_3_with_real_dependencies():
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'resilient_mas_ros'
    deps = {e.text for e in root if e.tag.endswith('depend')}
    for d in ('rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'python3-numpy',
              'python3-scipy', 'python3-yaml', 'python3-matplotlib', 'python3-pytest'):
        assert d in deps, d
    assert root.find('export/build_type').text == 'ament_python'


# what each third-party import of the package is declared as, in package.xml and setup.py
IMPORTS = {'rclpy': ('rclpy', None), 'rcl_interfaces': ('rcl_interfaces', None),
           'builtin_interfaces': ('builtin_interfaces', None),
           'ament_index_python': ('ament_index_python', None),
           'std_msgs': ('std_msgs', None), 'sensor_msgs': ('sensor_msgs', None),
           'geometry_msgs': ('geometry_msgs', None), 'rosgraph_msgs': ('rosgraph_msgs', None),
           'diagnostic_msgs': ('diagnostic_msgs', None),
           'launch': ('launch', None), 'launch_ros': ('launch_ros', None),
           'numpy': ('python3-numpy', 'numpy'), 'scipy': ('python3-scipy', 'scipy'),
           'numba': ('python3-numba', 'numba'),
           'yaml': ('python3-yaml', 'PyYAML'), 'matplotlib': ('python3-matplotlib', 'matplotlib'),
           'mcap': ('python3-mcap-pip', 'mcap'), 'zstandard': ('python3-zstandard', 'zstandard'),
           'tqdm': ('python3-tqdm', 'tqdm'), 'rich': ('python3-rich', 'rich')}
OPTIONAL = {'distributed': 'distributed', 'pyarrow': 'pyarrow', 'foxglove': 'foxglove-sdk'}
"""Imported only by the features that need them (sweep --scheduler and --parquet, the live view):
setup.py extras."""


def _third_party_imports():
    import ast
    found = set()
    files = list((ROOT / 'resilient_mas_ros').rglob('*.py')) + list((ROOT / 'launch').glob('*.py'))
    for path in files:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split('.')[0])
    return {m for m in found if m not in sys.stdlib_module_names and m != 'resilient_mas_ros'}


def test_every_import_is_a_declared_dependency():
    root = ET.parse(ROOT / 'package.xml').getroot()
    deps = {e.text for e in root if e.tag.endswith('depend')}
    text = (ROOT / 'setup.py').read_text()
    for mod in sorted(_third_party_imports()):
        if mod in OPTIONAL:
            assert f"'{OPTIONAL[mod]}'" in text.split('extras_require', 1)[1], \
                f'setup.py extras_require lacks {OPTIONAL[mod]}'
            continue
        assert mod in IMPORTS, f'{mod} is imported but not known to this test: declare it'
        key, pip = IMPORTS[mod]
        assert key in deps, f'package.xml lacks {key} (imported as {mod})'
        if pip is not None:
            assert f"'{pip}'" in text, f'setup.py install_requires lacks {pip}'
    for key in ('python3-pytest', 'python3-pytest-timeout'):
        assert key in deps, key
    assert 'tests_require' not in text   # deprecated in setuptools


def test_one_version_source():
    """package.xml holds the version; setup.py and __version__ take it from there."""
    import re

    from resilient_mas_ros import __version__
    version = ET.parse(ROOT / 'package.xml').getroot().findtext('version')
    assert re.fullmatch(r'\d+\.\d+\.\d+', version)
    assert __version__ == version
    for path in [ROOT / 'setup.py'] + list((ROOT / 'resilient_mas_ros').rglob('*.py')):
        assert version not in path.read_text(), f'{path} writes the version {version} again'


def test_license_is_the_apache_2_text():
    text = (ROOT / 'LICENSE').read_text()
    assert 'Apache License' in text and 'Version 2.0, January 2004' in text
    assert 'END OF TERMS AND CONDITIONS' in text and len(text) > 10000
    assert ET.parse(ROOT / 'package.xml').getroot().findtext('license') == 'Apache-2.0'
    assert "license='Apache-2.0'" in (ROOT / 'setup.py').read_text()


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_colcon_build_installs_the_package(tmp_path):
    colcon = tools.executable('colcon')
    ws = tmp_path / 'ws'
    (ws / 'src').mkdir(parents=True)
    # a clean copy of the sources, as a workspace would have them
    shutil.copytree(ROOT, ws / 'src' / 'resilient_mas_ros',
                    ignore=shutil.ignore_patterns('.venv', '.ament-lint', '.git', 'build',
                                                  'install', 'log', '__pycache__',
                                                  '*.egg-info', 'out'))
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    res = subprocess.run([colcon, 'build', '--packages-select', 'resilient_mas_ros'],
                         cwd=ws, env=env, capture_output=True, text=True, timeout=540)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    inst = ws / 'install' / 'resilient_mas_ros'
    share = inst / 'share' / 'resilient_mas_ros'
    assert (share / 'package.xml').is_file()
    assert (inst / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'resilient_mas_ros').is_file()
    for cfg in ('paper_theorem1.yaml', 'paper_theorem2.yaml', 'paper_theorem3.yaml',
                'paper_theorem4.yaml'):
        assert (share / 'config' / cfg).is_file(), cfg
    assert (share / 'config' / 'fastdds_network.xml').is_file()   # used by --network
    assert (share / 'config' / 'diagnostics' / 'analyzers.yaml').is_file()
    assert (share / 'scripts' / 'run_scenario.sh').is_file()
    assert (share / 'scripts' / 'followers.sh').is_file()
    assert (share / 'config' / 'scale_100.yaml').is_file()
    for role in ('team', 'leader', 'follower', 'fault_injector', 'monitor', 'recorder'):
        assert (share / 'launch' / f'{role}.launch.py').is_file(), role
    for exe in ('leader', 'follower', 'followers', 'fault_injector', 'monitor', 'recorder',
                'replay', 'resilient-mas'):
        assert (inst / 'lib' / 'resilient_mas_ros' / exe).is_file(), exe


def test_env_sh_names_the_wheels_distribution_unless_one_is_set():
    """``scripts/env.sh`` exports ROS_DISTRO (ros2 doctor reads it); a sourced ROS 2's wins."""
    from resilient_mas_ros.recording.bag_metadata import WHEEL_DISTRO

    def distro(env):
        res = subprocess.run(['bash', '-c', 'source scripts/env.sh && echo "$ROS_DISTRO"'],
                             cwd=ROOT, env=env, capture_output=True, text=True, timeout=60)
        assert res.returncode == 0, res.stderr
        return res.stdout.strip()

    bare = {k: v for k, v in os.environ.items() if k != 'ROS_DISTRO'}
    assert distro(bare) == WHEEL_DISTRO == 'kilted'
    assert distro(dict(bare, ROS_DISTRO='rolling')) == 'rolling'


def test_env_sh_checked_once_keeps_its_defaults_in_child_scripts():
    """A script started by a set-up one skips the import checks, not the environment's defaults."""
    res = subprocess.run(
        ['bash', '-c', 'source scripts/env.sh && unset ROS_AUTOMATIC_DISCOVERY_RANGE '
         'OPENBLAS_NUM_THREADS && echo "$_RMAS_ENV_OK" && '
         'bash -c "source scripts/env.sh && echo \\$ROS_AUTOMATIC_DISCOVERY_RANGE '
         '\\$OPENBLAS_NUM_THREADS \\$ROS_DISTRO"'],
        cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    marker, child = res.stdout.split('\n')[:2]
    assert marker.endswith('/python3'), marker
    assert child.split() == ['LOCALHOST', '1', os.environ.get('ROS_DISTRO', 'kilted')], child
