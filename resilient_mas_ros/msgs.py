"""Conversions between core arrays and ROS messages (the only place that knows the layout).

State-like messages are ``sensor_msgs/JointState``: ``name`` = component names, ``position`` =
values, ``header.stamp`` = run start + k dt (integer nanoseconds, so a reader recovers the
scenario time ``t = (stamp - start_ns) / 1e9`` and the step ``k`` exactly).
"""
import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState


def stamp_from_ns(ns):
    """builtin_interfaces/Time from integer nanoseconds."""
    ns = int(ns)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ns_from_stamp(stamp):
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def joint_state(names, values, stamp_ns, frame_id=''):
    """JointState with ``position = values`` (any float array of len(names))."""
    msg = JointState()
    msg.header.stamp = stamp_from_ns(stamp_ns)
    msg.header.frame_id = frame_id
    msg.name = list(names)
    msg.position = [float(v) for v in values]
    return msg


def values(msg):
    """``position`` of a JointState as a float ndarray."""
    return np.asarray(msg.position, dtype=float)


def estimate_names(labels, state_names):
    """Component names of the estimates message: ``'<label>/<state>'``."""
    return [f'{lb}/{s}' for lb in labels for s in state_names]


def fault_names(state_names, input_names):
    """Component names of the applied-fault message: ``sensor/<state>``, ``actuator/<input>``."""
    return [f'sensor/{s}' for s in state_names] + [f'actuator/{u}' for u in input_names]
