# Paper section 5, Theorem 4: H-infinity protocol (38)-(42) under an UNBOUNDED sensor ramp and
# a bounded actuator fault. See paper_theorem3.yaml for the meaning of every key.
name: paper_theorem4
description: >-
  Sensor fault [0.2 t, 0, 0, 0] (unbounded ramp) and actuator fault 0.1 sin(t) on every agent.
plant:
  model: two_mass_spring
  params: {k1: 3.0, k2: 2.0, m1: 1.1, m2: 0.9}
graph:
  adjacency: [[0, 0, 0, 1], [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]
  pinning: [1, 0, 0, 0]
protocol: theorem4
design:
  c: 15
  hinf: {method: pole_placement, omega: 1.0, zeta: 0.9}
faults:
  - {agents: all, channel: sensor, profile: ramp, slope: 0.2, components: [y1]}
  - {agents: all, channel: actuator, profile: sinusoid, amplitude: 0.1}
initial: {seed: 1}
simulation: {dt: 0.001, duration: 30.0, realtime_rate: 100.0}
metrics: {index_components: [y1, y2]}
