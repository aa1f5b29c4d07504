"""Resilient adaptive and H-infinity control of multi-agent systems on ROS 2."""

__version__ = '0.1.0'
