# S0 (spec 6.1): position stage, nominal plant, step disturbances at 3, 6, 9, 12, 15 s.
name: S0
description: position stage, step disturbances injected at 3, 6, 9, 12, 15 s
duration: 20.0        # [s]
dt: 0.001             # control period and plant step [s] (spec: T_s = 1 ms)
seed: 0
neighbour_data: previous_step   # followers use neighbours' shared state of the previous step
integrator: {method: semi_implicit_euler, substeps: 1}
topology: {file: ../topologies/all_to_all_3.yaml}
plant:
  kind: normalized_cylinder
  params: {mass: 1.0, damping: 0.5, b_u: 1.0}
  initial_positions: [0.20, -0.15, 0.10]    # followers 1..3; the leader starts at 0
  initial_velocities: [0.0, 0.0, 0.0]
reference: {kind: sinusoid, amplitude: 1.0, omega: 1.0}   # x0 = sin(t)
disturbance:
  kind: steps
  times: [3.0, 6.0, 9.0, 12.0, 15.0]
  levels: [0.0, 0.8, -0.8, 1.0, -1.0, 0.5]
controller: {name: ftsmc}
metrics: {follower: 1, eps: 0.025, t_w: 1.0, t_d: 3.0, st2_all: false}
