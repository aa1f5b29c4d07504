"""ROS 2 nodes: thin plumbing around the numeric core (messages in -> numpy -> core -> out)."""
