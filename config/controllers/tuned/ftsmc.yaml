# Gains of 'ftsmc' from `hydrosync tune` (generated; rerun the command instead of editing).
controller: ftsmc
gain_set: tuned
params: {lambda1: 3.72, K2: 18.6, gamma_a: 4.73}
tuning:
  procedure: equal-budget Latin-hypercube search around the spec defaults
  objective: RMSE of follower 1 on S0 (seed 0)
  constraint: run completed and energy E = integral of u^2 dt <= 25
  budget: 16
  box: '[0.25, 4] x spec default, log-uniform'
  sample_seed: 0
  spec_default: {lambda1: 2.0, K2: 5.0, gamma_a: 5.0}
  chosen: 'candidate 4 of 16 (0 = spec default): lowest RMSE among 16 feasible'
  rmse: 0.0121449
  energy_u2: 18.4859
  spec_default_rmse: 0.0189258
  spec_default_energy_u2: 14.9013
