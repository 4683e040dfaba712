# A0 (spec 2.4): angle-coordination stage, 2-joint Euler-Lagrange arms, multi-step reference,
# disturbance [2, 1] N m on [9, 12) s. Angles in radians (degrees in the comments).
name: A0
description: angle stage, multi-step reference with steps at 3, 6, 9, 12, 15 s, disturbance on [9, 12) s
duration: 20.0
dt: 0.001
seed: 0
neighbour_data: previous_step
integrator: {method: semi_implicit_euler, substeps: 1}
topology: {file: ../topologies/all_to_all_3.yaml}
plant:
  kind: two_link_arm
  params: {}
  initial_positions:                  # (-85, 3), (-95, -3), (-88, 0) degrees
    - [-1.4835298641951802, 0.05235987755982989]
    - [-1.6580627893946132, -0.05235987755982989]
    - [-1.53588974175501, 0.0]
  initial_velocities: [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]
reference:
  kind: multi_step
  times: [3.0, 6.0, 9.0, 12.0, 15.0]
  levels:                             # q1: -90 .. -10 deg in 16 deg steps; q2 keeps q1 + q2 = -90 deg
    - [-1.5707963267948966, 0.0]
    - [-1.2915436464758039, -0.2792526803190927]
    - [-1.0122909661567112, -0.5585053606381855]
    - [-0.7330382858376184, -0.8377580409572781]
    - [-0.4537856055185257, -1.1170107212763709]
    - [-0.17453292519943295, -1.3962634015954636]
disturbance:
  kind: steps
  times: [9.0, 12.0]
  levels: [[0.0, 0.0], [2.0, 1.0], [0.0, 0.0]]
controller: {name: ftsmc}
metrics: {follower: 1, eps: 0.025, t_w: 1.0, t_d: 9.0, st2_all: true}
