# Controller comparison of paper A (spec 6) and the ARC run of paper B (spec 11).
#
#   hydrosync compare config/comparison.yaml --out runs/comparison --report docs/paper_comparison.md
#
# runs every controller on every scenario below (a controller whose stages do not include the
# plant's stage is skipped and listed), writes one bag per run to runs/comparison/bags/, the
# results table to runs/comparison/results.{csv,json,md}, and regenerates the report with its
# figures (docs/figures/). `hydrosync tune config/comparison.yaml` rewrites the gain files of the
# `tuned` set (config/controllers/tuned/) from the tuning section.
comparison:
  name: paper A comparison
  description: >-
    Paper A's seven controllers on the position stage (S0-S3, plus the calibration variant S0-L)
    and the angle stage (A0); paper B's observer-based ARC on the 3-DOF arm (B0).
  controllers: [ftsmc, smc, etasmc, pid, fixed_time_smc, dobc, asmc, arc]
  seeds: 10                 # seeds of a noise-driven scenario without draws: its seed, seed + 1, ...
  # What the paper lost is drawn (position stage): each follower's initial position and one factor
  # on every disturbance level per draw; draw k is the same for every scenario and method and is
  # also the noise seed. The report gives every metric as mean [bootstrap 95 % interval] over them.
  draws:
    count: 20
    seed: 0
    initial_positions: [-0.25, 0.25]
    disturbance_scale: [0.75, 1.25]
  scenarios:
    - file: scenarios/s0_step_disturbances.yaml
    # Calibration variant (spec 7: the step levels are a calibration knob). The default levels
    # are rejected inside the band (ST2 = 0 for most methods); doubling them is the smallest
    # integer scale at which ST2 separates the methods. SMC's fixed K = 1.2 cannot reject the
    # doubled levels of 1.6 and 2.0, so this is not the paper's (unknown) setup either.
    - file: scenarios/s0_step_disturbances.yaml
      name: S0-L
      description: position stage, S0 step levels doubled (0, 1.6, -1.6, 2, -2, 1) - calibration variant
      override:
        disturbance: {levels: [0.0, 1.6, -1.6, 2.0, -2.0, 1.0]}
    - file: scenarios/s1_continuous_disturbance.yaml
    - file: scenarios/s2_p1_mass.yaml
    - file: scenarios/s2_p2_damping.yaml
    - file: scenarios/s2_p3_both.yaml
    - file: scenarios/s3_nonideal.yaml
    # S0 on a chain of five that the leader reaches at follower 1 only: followers 2-5 track their
    # leader estimates (docs/conventions.md, "Leader estimation"); report section 6b
    - file: scenarios/s0_chain5_first.yaml
    - file: scenarios/a0_angle_stage.yaml
    - file: scenarios/b0_arc_arm.yaml       # full 8 s horizon at 1e-4 s (about 35 s of wall time)
  gain_sets:
    - name: spec            # every controller's Params defaults: the paper's values where stated
                            # (SMC K = 1.2, lambda = 0.8; ARC: paper B's simulation set), spec [A] elsewhere
    - name: tuned           # gain files written by `hydrosync tune` (equal budget, see tuning)
      dir: controllers/tuned
      # position-stage gains, run on the scenarios the paper reports numbers for (not S3: its 10
      # seeds would add 70 runs to the regeneration time)
      scenarios: [S0, S0-L, S1, S2-P1, S2-P2, S2-P3]
  # Equal-budget tuning on Optuna (`hydrosync tune config/comparison.yaml`, evaluation/campaigns/tuning.py): one
  # study per controller in controllers/tuned/tuning.db, the same sampler (TPE, seed 0) and budget for
  # every one; each of its 2-3 main gains log-uniform in [1/4, 4] x its spec default, trial 0 the spec
  # default. Objectives on S0, each the mean over the followers and 4 training draws: the tracking error
  # (RMSE + RMSE after t_d) / 2 and the energy ∫u²dt (Pareto front: controllers/tuned/pareto.png). The
  # training draws are draws 1000-1003 of the draws section above; the comparison runs draws 0-19, so
  # its results for the tuned gains are held out. Chosen: the front's lowest error with energy at most
  # energy_cap = 25, twice the ∫u²dt ≈ 12.5 that following the leader alone needs (spec 3.2), so that
  # no law buys accuracy with chattering; a trial with a run that does not complete is infeasible.
  # 1,680 runs in batches: about 3.5 min on 2 cores (`--jobs 2`; the gain files' header gives the time).
  tuning:
    scenario: S0
    budget: 60
    train_draws: 4
    train_seed: 1000
    sampler: tpe
    objective: pareto
    batch_trials: 6
    box: [0.25, 4.0]
    sample_seed: 0
    energy_cap: 25.0
    digits: 3
    out: controllers/tuned
    gains:
      ftsmc: [lambda1, K2, gamma_a]
      smc: [K, lam]
      etasmc: [K0, gamma_K, lam]
      pid: [Kp, Ki, Kd]
      fixed_time_smc: [k1, k2, lam]
      dobc: [lam, k_s, L]
      asmc: [K0, gamma_K, lam]
  # Which scenarios the report sets beside which of the paper's numbers (spec 6.2).
  report:
    dual_stage: [S0, S0-L]
    continuous: S1
    perturbation: {P0: S0, P1: S2-P1, P2: S2-P2, P3: S2-P3}
    nonideal: S3
    angle: A0
    arc: B0
