"""One fault_injector process (usable on its own host of the ROS domain).

    ros2 launch resilient_mas_ros fault_injector.launch.py scenario:=paper_theorem4

Arguments: `ros2 launch resilient_mas_ros fault_injector.launch.py --show-args`.
"""
from resilient_mas_ros.nodes.launch_support import launch_description


def generate_launch_description():
    """Launch description of the fault_injector."""
    return launch_description('fault_injector')
