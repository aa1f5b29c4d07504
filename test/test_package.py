"""The package builds as it would in a ROS 2 workspace (colcon), and installs what it must."""
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from ros_procs import ROOT


def test_package_xml_is_format_3_with_real_dependencies():
    root = ET.parse(ROOT / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'resilient_mas_ros'
    deps = {e.text for e in root if e.tag.endswith('depend')}
    for d in ('rclpy', 'std_msgs', 'sensor_msgs', 'geometry_msgs', 'python3-numpy',
              'python3-scipy', 'python3-yaml', 'python3-matplotlib', 'python3-pytest'):
        assert d in deps, d
    assert root.find('export/build_type').text == 'ament_python'


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_colcon_build_installs_the_package(tmp_path):
    colcon = shutil.which('colcon') or os.path.join(os.path.dirname(sys.executable), 'colcon')
    if not os.path.exists(colcon):
        pytest.skip('colcon is not installed (scripts/bootstrap.sh installs it)')
    ws = tmp_path / 'ws'
    (ws / 'src').mkdir(parents=True)
    # a clean copy of the sources, as a workspace would have them
    shutil.copytree(ROOT, ws / 'src' / 'resilient_mas_ros',
                    ignore=shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log',
                                                  '__pycache__', '*.egg-info', 'out'))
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
    assert (share / 'scripts' / 'run_scenario.sh').is_file()
    for exe in ('leader', 'follower', 'fault_injector', 'monitor', 'recorder', 'replay',
                'resilient-mas'):
        assert (inst / 'lib' / 'resilient_mas_ros' / exe).is_file(), exe
