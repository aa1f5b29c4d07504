# Theorem 1 (adaptive, sensor faults only), not simulated in the paper: docs/method.md section 5
# defines it as the Theorem 3 sensor fault with no actuator fault. Keys: see paper_theorem3.yaml.
name: paper_theorem1
description: Sensor fault 0.5 sin(t) on every state component; no actuator fault.
plant:
  model: two_mass_spring
  params: {k1: 3.0, k2: 2.0, m1: 1.1, m2: 0.9}
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
  pinning: [1, 0, 0, 0]
protocol: theorem1
design: {c: 15, a_s: 0.1, Q_s: identity}
faults:
  - {agents: all, channel: sensor, profile: sinusoid, amplitude: 0.5, components: all}
initial: {seed: 1}
simulation: {dt: 0.001, duration: 30.0, realtime_rate: 100.0}
metrics: {index_components: [y1, y2]}
