# diagnostic_aggregator configuration for a resilient_mas_ros team: groups the statuses every
# node publishes on /diagnostics ("<node>: <check>", e.g. "/follower_2/follower: liveness") by
# agent and by concern. Use it with the ROS 2 diagnostic_aggregator package (not part of this
# project's dependencies):
#   ros2 run diagnostic_aggregator aggregator_node --ros-args \
#     --params-file config/diagnostics/analyzers.yaml
# then watch /diagnostics_agg (rqt_robot_monitor, Foxglove). A status can sit in several
# groups: its agent's and its concern's.
analyzers:
  ros__parameters:
    path: Team
    agents:
      type: diagnostic_aggregator/AnalyzerGroup
      path: Agents
      analyzers:
        leader:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Leader
          startswith: ['/leader:']
        followers:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Followers
          startswith: ['/follower_']
        fault_injector:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Fault injector
          startswith: ['/fault_injector:']
        monitor:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Monitor
          startswith: ['/monitor:']
        recorder:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Recorder
          startswith: ['/recorder:']
    tools:
      type: diagnostic_aggregator/AnalyzerGroup
      path: Tools
      analyzers:
        live_view:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Live view
          startswith: ['/live_view:']
    concerns:
      type: diagnostic_aggregator/AnalyzerGroup
      path: Concerns
      analyzers:
        integrity:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Integrity
          contains: [': intruders', ': eavesdroppers', ': rejected messages']
        fault_channel:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Fault channel
          contains: [': fault channel', ': fault sets', ': commands', ': command journal',
                     ': live view']
        fault_estimates:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Fault estimates
          contains: [': fault estimate']
        liveness:
          type: diagnostic_aggregator/GenericAnalyzer
          path: Liveness
          contains: [': liveness']
