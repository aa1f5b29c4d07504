# Theorem 2 (H-infinity, sensor faults only), not simulated in the paper: docs/method.md section 5
# defines it as the Theorem 4 ramp with no actuator fault. Keys: see paper_theorem3.yaml.
name: paper_theorem2
description: Sensor fault [0.2 t, 0, 0, 0] (unbounded ramp); no actuator fault.
plant:
  model: two_mass_spring
  params: {k1: 3.0, k2: 2.0, m1: 1.1, m2: 0.9}
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
  pinning: [1, 0, 0, 0]
protocol: theorem2
design:
  c: 15
  hinf: {method: pole_placement, omega: 1.0, zeta: 0.9}
faults:
  - {agents: all, channel: sensor, profile: ramp, slope: 0.2, components: [y1]}
initial: {seed: 1}
simulation: {dt: 0.001, duration: 30.0, realtime_rate: 100.0}
metrics: {index_components: [y1, y2]}
