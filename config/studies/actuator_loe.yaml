# Study (docs/results.md, "Where the proposed protocols lose"): actuator loss of effectiveness,
# u_bar = effectiveness * u on every follower, no sensor fault. Swept with
#   resilient-mas sweep config/studies/actuator_loe.yaml --set faults.0.effectiveness=...
name: actuator_loe
description: Actuator loss of effectiveness on every follower, no sensor fault.
plant: {model: two_mass_spring}
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
  pinning: [1, 0, 0, 0]
protocol: theorem4
faults:
  - {agents: all, channel: actuator, profile: loss_of_effectiveness, effectiveness: 0.5}
initial: {seed: 1}
simulation: {dt: 0.001, duration: 30.0}
