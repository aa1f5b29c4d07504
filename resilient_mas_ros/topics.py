# Copyright 2026 The resilient_mas_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Every ROS topic name of the system, in one place (no names glued elsewhere); no ROS import.

Names are relative where a node lives in an agent namespace (``/follower_3`` etc.), so the
same follower code serves every agent; absolute names are shared by the whole team.

The QoS of each kind of topic is ROS-side, in :mod:`resilient_mas_ros.nodes.qos`; the
choices (why):

* state streams (measurement, shared vector, inputs, ground truth, faults, estimates, leader,
  index): RELIABLE, VOLATILE, depth ``STATE_DEPTH``. Reliable because lockstep mode must not
  lose a step; a deep writer history so that a slow reader is not overrun; volatile so that a
  reader that comes later (``ros2 topic echo``, which adopts the publishers' reliability and
  durability) gets the current samples, not an old history it cannot hold ("message lost").
  A participant still gets every step from step 0: the leader starts the run only when every
  participant's subscriptions and the publishers they need are matched, both ways
  (:mod:`resilient_mas_ros.start_barrier`). A participant that comes back into a running run
  (a restarted follower or leader) gets no history; it never needed one: it resumes from its
  own store and the current samples (``core.resilience``).
* configuration that late joiners need (start signal, per-follower fault sets, ready
  announcements, the injector's last event) and the monotonic lockstep counters (progress,
  window: the latest value is the truth): RELIABLE + TRANSIENT_LOCAL, depth 1.
* commands to the fault injector: RELIABLE, VOLATILE, KEEP_ALL: the injector's reader never
  drops a command it has not taken (a burst is flow-controlled, not lost); a writer that
  keeps fewer (``ros2 topic pub`` keeps 10) can lose its own oldest unacknowledged commands
  in a burst, and the injector then counts them in an ``overloaded`` event. The injector is
  the only subscriber (the recorder records the events, which echo every command). Its
  events: RELIABLE + TRANSIENT_LOCAL, depth ``EVENTS_DEPTH`` (a sender that subscribes a
  moment late still finds its answer, by command id); the newest event alone is latched on
  ``INJECTOR_LAST_EVENT`` (depth 1), so that ``ros2 topic echo --once`` shows the latest answer.
"""
import re

LEADER_NS = '/leader'
INJECTOR_NS = '/fault_injector'
MONITOR_NS = '/monitor'

# -- node names (the graph check below knows who may publish what by these) ---------------------
LEADER_NODE = 'leader'                      # in namespace /
FOLLOWER_NODE = 'follower'                  # in namespace /follower_<id>
INJECTOR_NODE = 'fault_injector'            # in namespace /
MONITOR_NODE = 'monitor'                    # in namespace /
RECORDER_NODE = 'recorder'                  # in namespace /
LIVE_VIEW_NODE = 'live_view'                # in namespace /: serves a run, is not of it

# -- leader (absolute) -------------------------------------------------------------------------
LEADER_STATE = '/leader/state'              # sensor_msgs/JointState x_0
START = '/mas/start'                        # std_msgs/String JSON {start_ns, dt_ns, mode, ...}
LOCKSTEP_WINDOW = '/mas/lockstep_window'    # std_msgs/Int64: highest step any node may compute
TEAM_POSES = '/mas/team_poses'              # geometry_msgs/PoseArray, mass positions

# -- per follower (relative, inside /follower_<id>) ---------------------------------------------
MEASURED_STATE = 'measured_state'           # JointState xbar_i (corrupted measurement)
SHARED = 'shared'                           # JointState s_i (no frame_id: not a pose)
INPUT_COMMANDED = 'input/commanded'         # JointState u_i
INPUT_APPLIED = 'input/applied'             # JointState ubar_i = u_i + delta_a
READY = 'ready'                             # std_msgs/String JSON {agent, protocol}, latched
FAULTS = 'faults'                           # std_msgs/String JSON fault set, from the injector
EVAL_GROUND_TRUTH = 'eval/ground_truth'     # JointState x_i   (evaluation only)
EVAL_FAULT = 'eval/applied_fault'           # JointState delta_s, delta_a (evaluation only)
EVAL_ESTIMATES = 'eval/estimates'           # JointState fault estimates (evaluation only)

# -- fault injector and monitor (absolute) -------------------------------------------------------
INJECTOR_COMMAND = '/fault_injector/command'    # std_msgs/String JSON commands
INJECTOR_EVENTS = '/fault_injector/events'      # std_msgs/String JSON events
# JointState ['index', 'follower_1', ...]: the live index, then each follower's term of it
MONITOR_INDEX = '/monitor/index'
MONITOR_PROGRESS = '/monitor/progress'          # std_msgs/Int64: last step the monitor scored
DIAGNOSTICS = '/diagnostics'                    # diagnostic_msgs/DiagnosticArray (ROS standard)
INJECTOR_LAST_EVENT = '/fault_injector/last_event'  # std_msgs/String JSON, latched: the newest
MONITOR_READY = '/monitor/ready'                # std_msgs/String JSON, latched: start barrier
RECORDER_READY = '/recorder/ready'              # std_msgs/String JSON, latched: start barrier

STATE_DEPTH = 1000
COMMAND_DEPTH = 100
EVENTS_DEPTH = 1000

_FOLLOWER_OWN = (MEASURED_STATE, SHARED, INPUT_COMMANDED, INPUT_APPLIED, READY,
                 EVAL_GROUND_TRUTH, EVAL_FAULT, EVAL_ESTIMATES)
_FOLLOWER_TOPIC = re.compile(r'/follower_([1-9][0-9]*)/(.+)')


def expected_publishers(topic):
    """
    Return the nodes that may publish on ``topic``, or None when anyone may.

    Return the nodes (fully qualified names) that may publish on ``topic``, or None when anyone may
    (commands, /clock, topics of other systems): the contract the intruder check uses.

    :param topic: absolute topic name.
    """
    fixed = {LEADER_STATE: '/' + LEADER_NODE, START: '/' + LEADER_NODE,
             LOCKSTEP_WINDOW: '/' + LEADER_NODE, TEAM_POSES: '/' + MONITOR_NODE,
             MONITOR_INDEX: '/' + MONITOR_NODE, MONITOR_PROGRESS: '/' + MONITOR_NODE,
             INJECTOR_EVENTS: '/' + INJECTOR_NODE, INJECTOR_LAST_EVENT: '/' + INJECTOR_NODE,
             MONITOR_READY: '/' + MONITOR_NODE, RECORDER_READY: '/' + RECORDER_NODE}
    if topic in fixed:
        return frozenset({fixed[topic]})
    m = _FOLLOWER_TOPIC.fullmatch(topic)
    if m:
        if m.group(2) == FAULTS:
            return frozenset({'/' + INJECTOR_NODE})
        if m.group(2) in _FOLLOWER_OWN:
            return frozenset({f'{follower_ns(m.group(1))}/{FOLLOWER_NODE}'})
    return None


def observer_publishes(node, topic):
    """
    Return True if ``node`` publishes ``topic`` as a watcher of runs, not as a team's member.

    The live view publishes its own status on ``/diagnostics`` and its clients' fault
    commands (for whichever run's injector reads them; a keyed injector checks them): started
    before a run, as people watch, it does not take the domain from the run.
    """
    return node == '/' + LIVE_VIEW_NODE and topic in (DIAGNOSTICS, INJECTOR_COMMAND)


def expected_subscribers(topic):
    """
    Return the nodes that may subscribe to ``topic``, or None when anyone may.

    Only the fault commands have such a contract: the injector is their one reader (the
    recorder records the events, which echo every accepted command); anyone else reading them
    captures signed commands to replay, which the injector's intruder check reports.
    """
    return frozenset({'/' + INJECTOR_NODE}) if topic == INJECTOR_COMMAND else None


_TEAM_NODE = re.compile(rf'/({LEADER_NODE}|{MONITOR_NODE}|{INJECTOR_NODE}|{RECORDER_NODE}|'
                        rf'follower_[1-9][0-9]*/{FOLLOWER_NODE})')
_TEAM_PREFIXES = ('/mas/', LEADER_NS + '/', MONITOR_NS + '/', INJECTOR_NS + '/', '/recorder/',
                  '/follower_')


def is_team_node(name):
    """Return True for the fully qualified name of a team's node (what a run starts)."""
    return bool(_TEAM_NODE.fullmatch(name))


def is_team_topic(topic):
    """
    Return True for a topic of a team, whose publishers a run's nodes would read as their own.

    The topics under its namespaces (``/mas``, ``/leader``, ``/follower_<i>``, ...) and
    ``/diagnostics``.
    """
    return topic == DIAGNOSTICS or topic.startswith(_TEAM_PREFIXES)


def follower_ns(agent_id):
    """Namespace of follower ``agent_id`` (1-based)."""
    return f'/follower_{int(agent_id)}'


def split_follower_topic(topic):
    """``'/follower_3/eval/ground_truth'`` -> ``(3, 'eval/ground_truth')``; None for others."""
    m = _FOLLOWER_TOPIC.fullmatch(topic)
    return (int(m.group(1)), m.group(2)) if m else None


def follower_topic(agent_id, relative):
    """Absolute name of a follower's relative topic, for nodes outside its namespace."""
    return f'{follower_ns(agent_id)}/{relative}'


FOLLOWER_STREAMS = (MEASURED_STATE, SHARED, INPUT_COMMANDED, INPUT_APPLIED, EVAL_GROUND_TRUTH,
                    EVAL_FAULT, EVAL_ESTIMATES)


def run_streams(agent_ids):
    """Absolute names of every state stream of a run (leader and followers ``agent_ids``)."""
    return [LEADER_STATE] + [follower_topic(i, t) for i in agent_ids for t in FOLLOWER_STREAMS]
