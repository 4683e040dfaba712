# S2/P2 (spec 6.1): true damping -30 %; S0 disturbances.
base: s0_step_disturbances.yaml
name: S2-P2
description: position stage, damping -30 %, step disturbances
perturbation: {mass: 1.0, damping: 0.7}
