# Gains of 'fixed_time_smc' from `hydrosync tune` (generated; rerun the command instead of editing).
controller: fixed_time_smc
gain_set: tuned
params: {k1: 10.2, k2: 1.01, lam: 2.18}
tuning:
  procedure: equal-budget Latin-hypercube search around the spec defaults
  objective: RMSE of follower 1 on S0 (seed 0)
  constraint: run completed and energy E = integral of u^2 dt <= 25
  budget: 16
  box: '[0.25, 4] x spec default, log-uniform'
  sample_seed: 0
  spec_default: {k1: 3.0, k2: 3.0, lam: 0.8}
  chosen: 'candidate 9 of 16 (0 = spec default): lowest RMSE among 16 feasible'
  rmse: 0.019032
  energy_u2: 16.8639
  spec_default_rmse: 0.0503235
  spec_default_energy_u2: 13.8344
