"""The whole team of a scenario (fault injector, monitor, followers, leader; the recorder with
record:=true), one process each. The launch ends when the run is finished.

    ros2 launch resilient_mas_ros team.launch.py mode:=realtime record:=true

Arguments: `ros2 launch resilient_mas_ros team.launch.py --show-args`.
"""
from resilient_mas_ros.nodes.launch_support import launch_description


def generate_launch_description():
    """Launch description of the team."""
    return launch_description('team')
