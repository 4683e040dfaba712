# Gains of 'asmc' from `hydrosync tune` (generated; rerun the command instead of editing).
controller: asmc
gain_set: tuned
params: {K0: 1.02, gamma_K: 3.7, lam: 2.64}
tuning:
  procedure: equal-budget Latin-hypercube search around the spec defaults
  objective: RMSE of follower 1 on S0 (seed 0)
  constraint: run completed and energy E = integral of u^2 dt <= 25
  budget: 16
  box: '[0.25, 4] x spec default, log-uniform'
  sample_seed: 0
  spec_default: {K0: 1.2, gamma_K: 2.0, lam: 0.8}
  chosen: 'candidate 11 of 16 (0 = spec default): lowest RMSE among 16 feasible'
  rmse: 0.015097
  energy_u2: 14.3359
  spec_default_rmse: 0.0215559
  spec_default_energy_u2: 13.4084
