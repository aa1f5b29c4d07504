# Study (docs/results.md, "Where the proposed protocols lose"): Gaussian measurement noise on every
# state component of every follower, each follower its own stream. Swept with
#   resilient-mas sweep config/studies/sensor_noise.yaml --set faults.0.std=...
name: sensor_noise
description: Independent Gaussian sensor noise on every follower.
plant: {model: two_mass_spring}
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
  pinning: [1, 0, 0, 0]
protocol: theorem4
faults:
  - {agents: all, channel: sensor, profile: noise, std: 0.05, seed: 11}
initial: {seed: 1}
simulation: {dt: 0.001, duration: 30.0}
