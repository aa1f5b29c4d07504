# Paper section 5, Theorem 3: adaptive protocol (31)-(36) under sensor AND actuator faults.
# Every key below is documented here once; the other scenario files use the same schema.
name: paper_theorem3
description: >-
  Two-mass-spring followers on the cycle 1->2->3->4->1, follower 1 pinned; sensor fault
  0.5 sin(t) on every state component and actuator fault 0.5 sin(t) on every agent.

plant:
  model: two_mass_spring          # or: linear, with A: [[..]], B: [[..]], state_names, input_names
  params: {k1: 3.0, k2: 2.0, m1: 1.1, m2: 0.9}   # N/m, N/m, kg, kg; state [y1, y1_dot, y2, y2_dot]

graph:
  # adjacency[i][j] = a_(i+1)(j+1) > 0 when follower i+1 receives from follower j+1.
  adjacency:
    - [0, 0, 0, 1]                # a_14 = 1: follower 1 receives from 4
    - [1, 0, 0, 0]                # a_21 = 1
    - [0, 1, 0, 0]                # a_32 = 1
    - [0, 0, 1, 0]                # a_43 = 1
  pinning: [1, 0, 0, 0]           # g_i: only follower 1 receives the leader
  # or, instead of adjacency/pinning, a generated graph (see config/scale_*.yaml):
  # generate: random_tree         # ring | line | star | random_tree | grid | erdos_renyi
  # followers: 64                 # N (at most 500)
  # seed: 2                       # the structure, extra edges and weights are drawn from it
  # pinned: [1]                   # followers receiving the leader (default [1])
  # weights: 1.0                  # a_ij, or [low, high] drawn uniformly per edge
  # pin_weight: 1.0               # g_i of the pinned followers
  # extra_edges: 0.0              # probability of each further directed edge (not erdos_renyi)
  # p: 0.1                        # erdos_renyi only: probability of each directed edge
  # bidirectional: false          # every structural edge both ways (not erdos_renyi)
  # columns: 8                    # grid only (default ceil(sqrt(N))); i receives from left, up

protocol: theorem3                # standard | theorem1 | theorem2 | theorem3 | theorem4

design:
  Q: identity                     # control ARE (12) weights: K = R^-1 B^T P
  R: 1
  Q_o: identity                   # observer ARE (13) weights: F_o = P_o R_o^-1
  R_o: identity
  c: 15                           # coupling gain; must exceed the bound (14)
  allow_low_coupling: false       # true turns "c below the bound" from an error into a warning
  a_s: 0.1                        # Theorem 1 leakage of the sensor-fault compensator
  a_d: 0.1                        # Theorem 3 leakage of the actuator-fault compensator
  Q_s: identity                   # Lyapunov weight of P_s (Theorem 1), 2n x 2n
  Q_F2: identity                  # Lyapunov weight of P_F2 (Theorem 3), 2n x 2n; the adaptation gain
  hinf:                           # H-infinity SOF gains F1, F2 (Lemma 1), always certified
    method: pole_placement        # pole_placement (default) | gamma_min (slow, cached) | iteration
    omega: 1.0                    # pole placement: each direction behaves as s^2 + 2 zeta omega s + omega^2
    zeta: 0.9
    Qbar: identity                # performance weights of the L2 gain, 2n x 2n
    Rbar: identity
    # gamma: 20                   # iteration only: target L2 gain (default: the start's certified gamma)
    # start: pole_placement       # iteration only: pole_placement | zero (the textbook M0 = 0; fails here)
    # maxiter: 4000               # gamma_min / iteration iteration budget
    # time_budget: 600            # gamma_min / iteration: seconds before the search is an error
  # gains_file: gains.json       # load identical gains from a file; relative to this file's folder;
  #                              # written if missing, but only inside this folder

faults:                           # scheduled faults; times in scenario seconds
  - agents: all                   # 'all', a list of follower ids, or {random: COUNT, seed: S}
    channel: sensor               # sensor (x_bar = x + delta_s) | actuator (u_bar = u + delta_a)
    profile: sinusoid             # bias | step | ramp | sinusoid | stuck | loss_of_effectiveness | noise | samples
    amplitude: 0.5
    frequency: 1.0                # rad/s
    components: all               # 'all', or indices (0-based) / names, e.g. [y1, y2]
    onset: 0.0                    # optional; default 0
    # duration: 5.0               # optional; default: forever
    # shared: true                # noise only: one stream for all listed agents (default: each
                                  # agent its own, seeded from seed and the agent id)
  - agents: all
    channel: actuator
    profile: sinusoid
    amplitude: 0.5

initial:
  seed: 1                         # leader x_0 then followers 1..N, uniform in [low, high] per component
  low: -1.0
  high: 1.0
  # leader: [0.5, 0, -0.5, 0]     # explicit states override the random draw
  # followers: [[...], [...], [...], [...]]

simulation:
  dt: 0.001                       # s, fixed step of the in-process simulator and of lockstep mode
  duration: 30.0                  # s
  realtime_rate: 100.0            # Hz, timer rate of the distributed realtime mode
  discretization: innovation_hold # protocol step: innovation_hold (default; zoh, predictor
                                  # for comparison only; see docs/discretization.md)

metrics:
  index_components: [y1, y2]      # Index(t) = sum_i sum_c |x_i,c - x_0,c|

# limits:
#   fault_value: 1.0e6            # largest magnitude of any fault parameter (value, slope, ...)
