# A small Monte Carlo study (16 runs of 4 s: about 10 s on 2 cores):
#
#   hydrosync study config/studies/example.yaml --out runs/study_example
#   hydrosync study config/studies/example.yaml --out runs/study_example --executor dask --workers 2 --no-bags
#
# Four points drawn from the ranges below (point k from the stream (seed, k), noise seed k), each run
# with both controllers on both topologies: the arms are compared on the same points. See docs/studies.md.
study:
  name: example
  description: S0 for 4 s, initial offset, disturbance size and the true mass drawn; FTSMC and PID on two graphs
  scenario: ../scenarios/s0_step_disturbances.yaml
  duration: 4.0             # past the first disturbance at 3 s (t_d), so the recovery metrics exist
  design: monte_carlo       # or factorial: every factor a list of levels, their Cartesian product is run
  samples: 4
  seed: 0
  controllers: [ftsmc, pid]
  gains: spec               # or a directory of gain files, e.g. ../controllers/tuned
  topologies:
    - ../topologies/all_to_all_3.yaml
    - {preset: chain, n: 3, pinned: first}
  factors:                  # monte_carlo: [low, high], uniform
    initial_offset: [-0.2, 0.2]     # added to every follower's initial position
    disturbance_scale: [0.5, 1.5]   # factor on every disturbance level
    mass: [0.8, 1.25]               # factor on the true plant's mass (the controllers' model stays)
