"""Recordings of a run: MCAP files rosbag2 accepts, written by the recorder node, read back here.

ROS-free on purpose (no rclpy import): :mod:`.msgdef` builds the ``ros2msg`` schema text of a
type from the installed ``.msg`` files, :mod:`.mcap_io` writes and reads the MCAP layout,
:mod:`.queue_writer` moves the file work off the ROS callback thread, :mod:`.playback` holds
the replay's selection and timing, :mod:`.cli` the ``resilient-mas`` subcommands on
recordings. The nodes (``nodes/recorder.py``, ``nodes/replay.py``) are plumbing around these.
"""
