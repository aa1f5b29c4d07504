# Study (docs/results.md, "Where the proposed protocols lose"): a constant sensor bias on every state
# component of every follower (inside Theorem 3's assumptions). Swept with
#   resilient-mas sweep config/studies/sensor_bias.yaml --set faults.0.value=...
name: sensor_bias
description: Constant sensor bias on every follower.
plant: {model: two_mass_spring}
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
  pinning: [1, 0, 0, 0]
protocol: theorem3
faults:
  - {agents: all, channel: sensor, profile: bias, value: 0.5}
initial: {seed: 1}
simulation: {dt: 0.001, duration: 30.0}
