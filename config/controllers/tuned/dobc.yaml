# Gains of 'dobc' from `hydrosync tune config/comparison.yaml --jobs 2` (generated; rerun the command instead of editing).
# That tuning (7 controllers) took 210 s of wall time on 2 processes.
controller: dobc
gain_set: tuned
params: {lam: 2.64, k_s: 12.2, L: 72.0}
tuning:
  procedure: 'Optuna study, tpe sampler (seed 0), the same for every controller: 60 trials, trial 0 the
    spec default, each gain log-uniform in [0.25, 4] x spec default'
  objective: mean over the followers and the 4 training draws on S0 of the error (RMSE + RMSE after t_d)
    / 2, and of the energy E = integral of u^2 dt (two objectives; Pareto front in pareto.csv)
  constraint: 'every training run completes; chosen gains: energy <= 25'
  train_draws: {count: 4, draws: 1000-1003, held_out: 'the comparison runs draws 0 to count - 1, never
      used here; its results for these gains are held out'}
  budget: 60
  sampler: tpe
  sample_seed: 0
  box: '[0.25, 4] x spec default, log-uniform'
  study: tuning.db, study 'dobc'
  trial: 54
  spec_default: {lam: 0.8, k_s: 5.0, L: 20.0}
  chosen: 'trial 54 of 60 (trial 0 = spec default): lowest error on the Pareto front (25 trials) with
    energy <= 25'
  error: 0.00668636
  rmse: 0.0130014
  energy_u2: 21.9583
  spec_default_error: 0.0217831
  spec_default_rmse: 0.0368399
  spec_default_energy_u2: 15.7244
