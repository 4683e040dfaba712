# Gains of 'smc' from `hydrosync tune config/comparison.yaml --jobs 2` (generated; rerun the command instead of editing).
# That tuning (7 controllers) took 210 s of wall time on 2 processes.
controller: smc
gain_set: tuned
params: {K: 1.01, lam: 2.37}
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
  study: tuning.db, study 'smc'
  trial: 4
  spec_default: {K: 1.2, lam: 0.8}
  chosen: 'trial 4 of 60 (trial 0 = spec default): lowest error on the Pareto front (35 trials) with energy
    <= 25'
  error: 0.0315614
  rmse: 0.0479213
  energy_u2: 23.1872
  spec_default_error: 0.0404809
  spec_default_rmse: 0.0714324
  spec_default_energy_u2: 30.1268
