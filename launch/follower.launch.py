"""One follower process (usable on its own host of the ROS domain).

    ros2 launch resilient_mas_ros follower.launch.py agent_id:=2 scenario:=paper_theorem4

Arguments: `ros2 launch resilient_mas_ros follower.launch.py --show-args`.
"""
from resilient_mas_ros.nodes.launch_support import launch_description


def generate_launch_description():
    """Launch description of the follower."""
    return launch_description('follower')
