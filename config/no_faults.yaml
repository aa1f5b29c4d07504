# Fault-free run of the paper example: every protocol must converge to the leader.
name: no_faults
description: Paper plant and graph, no faults.
plant: {model: two_mass_spring}
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
  pinning: [1, 0, 0, 0]
protocol: theorem4
faults: []
initial: {seed: 1}
simulation: {dt: 0.001, duration: 30.0, realtime_rate: 100.0}
