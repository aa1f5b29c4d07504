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

"""Resilient adaptive and H-infinity control of multi-agent systems on ROS 2."""


def _version():
    """
    Return the version of package.xml (the one source).

    Installed metadata, else the checkout's.
    """
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version('resilient_mas_ros')
    except PackageNotFoundError:   # a plain source tree on PYTHONPATH
        import os
        import xml.etree.ElementTree as ET
        xml = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                           'package.xml')
        return ET.parse(xml).getroot().findtext('version')


__version__ = _version()
