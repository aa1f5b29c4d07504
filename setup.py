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

"""ament_python package set-up for resilient_mas_ros (the version comes from package.xml)."""
from glob import glob
import os
import xml.etree.ElementTree as ET

from setuptools import find_packages, setup

package_name = 'resilient_mas_ros'
_here = os.path.dirname(os.path.abspath(__file__))
version = ET.parse(os.path.join(_here, 'package.xml')).getroot().findtext('version')

setup(
    name=package_name,
    version=version,
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + package_name + '/config/diagnostics', glob('config/diagnostics/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/scripts', glob('scripts/*.sh')),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'numba', 'PyYAML', 'matplotlib',
                      'mcap', 'zstandard', 'tqdm', 'rich'],
    extras_require={'test': ['pytest', 'pytest-timeout', 'rosbags', 'flake8', 'pymcap-cli'],
                    # sweeps on a Dask cluster (--scheduler) and Parquet exports (--parquet)
                    'studies': ['distributed', 'pyarrow'],
                    # the live view (a Foxglove WebSocket server)
                    'live': ['foxglove-sdk']},
    zip_safe=True,
    maintainer='resilient_mas_ros developers',
    maintainer_email='dev@resilient-mas-ros.invalid',
    description='Resilient adaptive and H-infinity leader-follower control on ROS 2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'resilient-mas = resilient_mas_ros.cli:main',
            'leader = resilient_mas_ros.nodes.leader:main',
            'follower = resilient_mas_ros.nodes.follower:main',
            'followers = resilient_mas_ros.nodes.followers:main',
            'fault_injector = resilient_mas_ros.nodes.fault_injector:main',
            'monitor = resilient_mas_ros.nodes.monitor:main',
            'recorder = resilient_mas_ros.nodes.recorder:main',
            'live_view = resilient_mas_ros.nodes.live_view:main',
            'replay = resilient_mas_ros.nodes.replay:main',
        ],
    },
)
