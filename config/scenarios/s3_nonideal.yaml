# S3 (spec 6.1): non-idealities for every controller; S0 disturbances.
# Per sample: delay buffer -> noise -> controller -> saturation -> rate limit -> plant.
base: s0_step_disturbances.yaml
name: S3
description: position stage, saturation 5, rate limit 50/s, noise, 5-sample delay, step disturbances
seed: 1
nonideal:
  saturation: 5.0          # |u| <= 5
  rate_limit: 50.0         # |du/dt| <= 50 1/s
  noise_position: 1.0e-3   # sigma_x
  noise_velocity: 1.0e-2   # sigma_v
  delay_steps: 5           # N_d samples
