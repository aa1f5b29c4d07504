"""Resilient adaptive and H-infinity control of multi-agent systems on ROS 2."""


def _version():
    """The version of package.xml (the one source): installed metadata, else the checkout's."""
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
