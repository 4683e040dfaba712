# Gains of 'ftsmc' from `hydrosync tune config/comparison.yaml --jobs 2` (generated; rerun the command instead of editing).
# That tuning (7 controllers) took 210 s of wall time on 2 processes.
controller: ftsmc
gain_set: tuned
params: {lambda1: 5.46, K2: 12.2, gamma_a: 19.6}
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
  study: tuning.db, study 'ftsmc'
  trial: 43
  spec_default: {lambda1: 2.0, K2: 5.0, gamma_a: 5.0}
  chosen: 'trial 43 of 60 (trial 0 = spec default): lowest error on the Pareto front (25 trials) with
    energy <= 25'
  error: 0.00769954
  rmse: 0.0126748
  energy_u2: 22.887
  spec_default_error: 0.0198449
  spec_default_rmse: 0.0304878
  spec_default_energy_u2: 16.4961
