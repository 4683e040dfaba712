# Gains of 'smc' from `hydrosync tune` (generated; rerun the command instead of editing).
controller: smc
gain_set: tuned
params: {K: 1.02, lam: 1.48}
tuning:
  procedure: equal-budget Latin-hypercube search around the spec defaults
  objective: RMSE of follower 1 on S0 (seed 0)
  constraint: run completed and energy E = integral of u^2 dt <= 25
  budget: 16
  box: '[0.25, 4] x spec default, log-uniform'
  sample_seed: 0
  spec_default: {K: 1.2, lam: 0.8}
  chosen: 'candidate 11 of 16 (0 = spec default): lowest RMSE among 7 feasible'
  rmse: 0.0157931
  energy_u2: 22.726
  spec_default_rmse: 0.0226289
  spec_default_energy_u2: 30.1569
