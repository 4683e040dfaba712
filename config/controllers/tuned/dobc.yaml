# Gains of 'dobc' from `hydrosync tune` (generated; rerun the command instead of editing).
controller: dobc
gain_set: tuned
params: {lam: 2.08, k_s: 3.2, L: 41.4}
tuning:
  procedure: equal-budget Latin-hypercube search around the spec defaults
  objective: RMSE of follower 1 on S0 (seed 0)
  constraint: run completed and energy E = integral of u^2 dt <= 25
  budget: 16
  box: '[0.25, 4] x spec default, log-uniform'
  sample_seed: 0
  spec_default: {lam: 0.8, k_s: 5.0, L: 20.0}
  chosen: 'candidate 10 of 16 (0 = spec default): lowest RMSE among 16 feasible'
  rmse: 0.0140616
  energy_u2: 14.1582
  spec_default_rmse: 0.0151481
  spec_default_energy_u2: 14.6473
