# S2/P1 (spec 6.1): true mass +30 %, controllers keep the nominal model; S0 disturbances.
base: s0_step_disturbances.yaml
name: S2-P1
description: position stage, mass +30 %, step disturbances
perturbation: {mass: 1.3, damping: 1.0}
