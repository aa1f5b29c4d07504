"""Every ROS topic name of the system, in one place (no names glued elsewhere); no ROS import.

Names are relative where a node lives in an agent namespace (``/follower_3`` etc.), so the
same follower code serves every agent; absolute names are shared by the whole team.

The QoS of each kind of topic is ROS-side, in :mod:`resilient_mas_ros.nodes.qos`; the
choices (why):

* state streams (measurement, shared vector, inputs, ground truth, faults, estimates, leader):
  RELIABLE, TRANSIENT_LOCAL, depth ``STATE_DEPTH``. Reliable because lockstep mode must not
  lose a step; a deep history so bursts are not dropped; transient-local because discovery
  takes up to seconds: a reader that matches a moment after the run started (the monitor, the
  recorder, a follower on a slow host) still gets the first samples instead of losing step 0.
  Lockstep's bounded window keeps every client within the depth.
* configuration that late joiners need (start signal, per-follower fault sets, protocol
  announcements): RELIABLE + TRANSIENT_LOCAL, depth 1 (the latest value is the truth).
* commands to the fault injector: RELIABLE, VOLATILE, depth ``COMMAND_DEPTH`` so a burst of
  commands is not lost; its events: RELIABLE + TRANSIENT_LOCAL, depth ``COMMAND_DEPTH``.
"""

LEADER_NS = '/leader'
INJECTOR_NS = '/fault_injector'
MONITOR_NS = '/monitor'

# -- leader (absolute) -------------------------------------------------------------------------
LEADER_STATE = '/leader/state'              # sensor_msgs/JointState x_0
START = '/mas/start'                        # std_msgs/String JSON {start_ns, dt_ns, mode, ...}
LOCKSTEP_WINDOW = '/mas/lockstep_window'    # std_msgs/Int64: highest step any node may compute
TEAM_POSES = '/mas/team_poses'              # geometry_msgs/PoseArray, mass positions

# -- per follower (relative, inside /follower_<id>) ---------------------------------------------
MEASURED_STATE = 'measured_state'           # JointState xbar_i (corrupted measurement)
SHARED = 'shared'                           # JointState s_i; header.frame_id = protocol name
INPUT_COMMANDED = 'input/commanded'         # JointState u_i
INPUT_APPLIED = 'input/applied'             # JointState ubar_i = u_i + delta_a
PROGRESS = 'lockstep/progress'              # std_msgs/Int64: last step this follower finished
READY = 'ready'                             # std_msgs/String JSON {agent, protocol}, latched
FAULTS = 'faults'                           # std_msgs/String JSON fault set, from the injector
EVAL_GROUND_TRUTH = 'eval/ground_truth'     # JointState x_i   (evaluation only)
EVAL_FAULT = 'eval/applied_fault'           # JointState delta_s, delta_a (evaluation only)
EVAL_ESTIMATES = 'eval/estimates'           # JointState fault estimates (evaluation only)

# -- fault injector and monitor (absolute) -------------------------------------------------------
INJECTOR_COMMAND = '/fault_injector/command'    # std_msgs/String JSON commands
INJECTOR_EVENTS = '/fault_injector/events'      # std_msgs/String JSON events
MONITOR_INDEX = '/monitor/index'                # JointState ['index'] live performance index
MONITOR_PROGRESS = '/monitor/progress'          # std_msgs/Int64: last step the monitor scored

STATE_DEPTH = 1000
COMMAND_DEPTH = 100


def follower_ns(agent_id):
    """Namespace of follower ``agent_id`` (1-based)."""
    return f'/follower_{int(agent_id)}'


def follower_topic(agent_id, relative):
    """Absolute name of a follower's relative topic, for nodes outside its namespace."""
    return f'{follower_ns(agent_id)}/{relative}'
