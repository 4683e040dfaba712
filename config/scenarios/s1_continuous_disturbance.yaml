# S1 (spec 6.1): continuous sinusoidal disturbance d = 2 sin(2 t) from t = 3 s.
base: s0_step_disturbances.yaml
name: S1
description: position stage, continuous disturbance 2 sin(2 t) for t >= 3 s
disturbance:
  kind: sinusoid
  amplitude: [2.0]
  omega: 2.0
  start: 3.0
