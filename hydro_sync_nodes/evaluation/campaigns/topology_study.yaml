# The topology study's base scenario (evaluation/campaigns/topology_study.py), shipped with the package:
# S0 (config/scenarios/s0_step_disturbances.yaml) with its bases resolved, without its topology
# (each case sets its own), and the non-idealities of S3 (s3_nonideal.yaml).
# test/evaluation/test_topology_study.py keeps it equal to those files.
scenario:
  name: S0
  description: position stage, step disturbances injected at 3, 6, 9, 12, 15 s
  duration: 20.0
  dt: 0.001
  seed: 0
  neighbour_data: previous_step
  integrator: {method: semi_implicit_euler, substeps: 1}
  plant:
    kind: normalized_cylinder
    params: {mass: 1.0, damping: 0.5, b_u: 1.0}
    initial_positions: [0.2, -0.15, 0.1]
    initial_velocities: [0.0, 0.0, 0.0]
  reference: {kind: sinusoid, amplitude: 1.0, omega: 1.0}
  disturbance:
    kind: steps
    times: [3.0, 6.0, 9.0, 12.0, 15.0]
    levels: [0.0, 0.8, -0.8, 1.0, -1.0, 0.5]
  controller: {name: ftsmc}
  metrics: {follower: 1, eps: 0.025, t_w: 1.0, t_d: 3.0, st2_all: false}
nonideal_s3: {saturation: 5.0, rate_limit: 50.0, noise_position: 0.001, noise_velocity: 0.01, delay_steps: 5}
