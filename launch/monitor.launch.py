"""One monitor process (usable on its own host of the ROS domain).

    ros2 launch resilient_mas_ros monitor.launch.py scenario:=paper_theorem4

Arguments: `ros2 launch resilient_mas_ros monitor.launch.py --show-args`.
"""
from resilient_mas_ros.nodes.launch_support import launch_description


def generate_launch_description():
    """Launch description of the monitor."""
    return launch_description('monitor')
