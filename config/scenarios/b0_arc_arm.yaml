# B0 (spec 8-11): one 3-DOF swing/boom/stick arm on single-rod cylinders tracking seed 001's
# sinusoids q_d = [0.9, 0.5, -0.6] + 0.25 sin(pi t) rad; true payload 20 kg.
name: B0
description: 3-DOF hydraulic arm, observer-based ARC, sinusoidal joint trajectories
duration: 8.0
dt: 0.0001            # spec 11.7: controller and plant at 1e-4 s
seed: 0
integrator: {method: rk4, substeps: 1}
topology: {adjacency: [[0]], pinning: [1]}
plant:
  kind: excavator_arm
  params: {payload: 20.0}
  initial_positions: [[0.9, 0.5, -0.6]]
  initial_velocities: [[0.7853981633974483, 0.7853981633974483, 0.7853981633974483]]   # q_d'(0) = 0.25 pi
reference:
  kind: sinusoid
  offset: [0.9, 0.5, -0.6]
  amplitude: 0.25
  omega: 3.141592653589793
controller: {name: arc}
metrics: {follower: 1, eps: 0.025, t_w: 1.0, t_d: 3.0, st2_all: false}
