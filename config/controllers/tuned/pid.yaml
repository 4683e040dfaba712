# Gains of 'pid' from `hydrosync tune` (generated; rerun the command instead of editing).
controller: pid
gain_set: tuned
params: {Kp: 119.0, Ki: 7.92, Kd: 14.2}
tuning:
  procedure: equal-budget Latin-hypercube search around the spec defaults
  objective: RMSE of follower 1 on S0 (seed 0)
  constraint: run completed and energy E = integral of u^2 dt <= 25
  budget: 16
  box: '[0.25, 4] x spec default, log-uniform'
  sample_seed: 0
  spec_default: {Kp: 40.0, Ki: 10.0, Kd: 12.0}
  chosen: 'candidate 13 of 16 (0 = spec default): lowest RMSE among 14 feasible'
  rmse: 0.0126849
  energy_u2: 19.7039
  spec_default_rmse: 0.0222367
  spec_default_energy_u2: 14.6988
