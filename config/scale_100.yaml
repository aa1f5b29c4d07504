# Scale: Theorem 4 (H-infinity protocol (38)-(42)) on a generated graph of 100 followers, the
# paper's faults (unbounded sensor ramp, actuator sinusoid) on a random subset of the team.
# See paper_theorem3.yaml for every key; graph.generate is documented there too.
name: scale_100
description: >-
  100 two-mass-spring followers on a generated graph; sensor ramp 0.2 t on y1 and actuator
  fault 0.1 sin(t) on a seeded random subset of the followers.
plant:
  model: two_mass_spring
  params: {k1: 3.0, k2: 2.0, m1: 1.1, m2: 0.9}
graph: {generate: random_tree, followers: 100, seed: 3, pinned: [1, 2, 3, 4], extra_edges: 0.005}
protocol: theorem4
design:
  c: 15
  hinf: {method: pole_placement, omega: 1.0, zeta: 0.9}
faults:
  - {agents: {random: 25, seed: 100}, channel: sensor, profile: ramp, slope: 0.2, components: [y1]}
  - {agents: {random: 25, seed: 100}, channel: actuator, profile: sinusoid, amplitude: 0.1}
initial: {seed: 100}
simulation: {dt: 0.001, duration: 30.0, realtime_rate: 100.0}
metrics: {index_components: [y1, y2]}
