# S2/P3 (spec 6.1): mass +30 % and damping -30 %; S0 disturbances.
base: s0_step_disturbances.yaml
name: S2-P3
description: position stage, mass +30 % and damping -30 %, step disturbances
perturbation: {mass: 1.3, damping: 0.7}
