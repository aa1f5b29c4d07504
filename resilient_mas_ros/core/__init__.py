"""Numeric core: plant, graph, gain design, protocols, faults, metrics, simulator.

Nothing in this package imports rclpy; the ROS nodes call into it.
"""
