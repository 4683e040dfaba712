# Paper A's numbers for its controller comparison, as the report sets them beside ours.
#
# Paper A: Gao, Yang, Ji, Yang, Lin, Huang, "Adaptive Sliding Mode with Finite-Time Convergence
# for Synchronized Hydraulic Multi-Arm Systems". Its tables are lost in the extracted text; the
# numbers survive in the prose of its section 7 (Algorithm Comparison and Analysis). Each number
# below gives the passage it is quoted from (`source`).
#
# Per number: `text` as the report prints it; `value` for ordering (default: `text` without a
# leading ≈); `range` the two ends of an "a → b" quote; `source` the passage, or
# "not found in the extracted text".
paper: 'Adaptive Sliding Mode with Finite-Time Convergence for Synchronized Hydraulic Multi-Arm Systems'

# The seven methods, in the order of the paper's comparison (FTSMCC is our ftsmc).
controllers:
  order: [ftsmc, smc, etasmc, pid, fixed_time_smc, dobc, asmc]
  source: >-
    this section compares the proposed FTSMCC with six baselines that are explicitly implemented
    in the simulation code: SMC, ETASMC (event-triggered adaptive sliding mode), PID, Fixed-Time
    (fixed-time reaching sliding-mode baseline), DOBC, and ASMC.

tables:
  # Dual-stage comparison (the paper's "Table 3", also called "Table 2"): RMSE and ST2 [s].
  dual_stage_rmse:
    ftsmc:
      text: '0.08277'
      source: &dual_rmse >-
        In the dual-stage settling-time comparison (Table 3), although PID and DOBC achieve
        slightly smaller RMSE values in some cases (e.g., PID: 0.07803; DOBC: 0.07614 versus
        FTSMCC: 0.08277)
    pid: {text: '0.07803', source: *dual_rmse}
    dobc: {text: '0.07614', source: *dual_rmse}
  dual_stage_st2:
    ftsmc:
      text: '1.10'
      source: &dual_st2 >-
        FTSMCC achieves the fastest post-disturbance recovery, with ST2 = 1.10 s, which is
        substantially shorter than PID (4.71 s), SMC (3.54 s), ETASMC/ASMC (2.70 s), and also
        faster than Fixed-Time (2.04 s) and DOBC (2.10 s).
    smc: {text: '3.54', source: *dual_st2}
    etasmc: {text: '2.70', source: *dual_st2}
    pid: {text: '4.71', source: *dual_st2}
    fixed_time_smc: {text: '2.04', source: *dual_st2}
    dobc: {text: '2.10', source: *dual_st2}
    asmc: {text: '2.70', source: *dual_st2}

  # Continuous-disturbance test: RMSE and control energy.
  continuous_rmse:
    ftsmc:
      text: '0.5880'
      source: >-
        under the continuous disturbance tests (Table 3), FTSMCC achieves competitive tracking
        accuracy (RMSE = 0.5880)
  continuous_energy:
    ftsmc:
      text: '47.08'
      source: &cont_energy >-
        while maintaining lower control energy (47.08) than PID (53.39) and DOBC (54.47), and is
        dramatically lower than the Fixed-Time baseline (77.39).
    pid: {text: '53.39', source: *cont_energy}
    fixed_time_smc: {text: '77.39', source: *cont_energy}
    dobc: {text: '54.47', source: *cont_energy}

  # Parameter perturbation (the paper's Tables 4 and 5): one approximate value per method
  # "across all cases" (the paper writes ~ for ≈).
  perturbation_rmse:
    ftsmc:
      text: '≈0.58448 → 0.58433'
      value: 0.5844
      range: [0.58448, 0.58433]
      source: >-
        Under parameter perturbations (Table 4 and Table 5), FTSMCC exhibits high consistency:
        its RMSE remains nearly unchanged across all parameter cases (approximately 0.58448 →
        0.58433)
    smc:
      text: '≈1.02'
      source: In contrast, SMC requires much higher energy (~37.5) while delivering the worst RMSE (~1.02)
    etasmc:
      text: '≈0.907'
      source: &pert_eta >-
        Although ETASMC/ASMC consume less energy (~8.26), their tracking accuracy deteriorates
        markedly (RMSE ≈ 0.907)
    asmc: {text: '≈0.907', source: *pert_eta}
  perturbation_energy:
    ftsmc:
      text: '≈13.317 → 13.332'
      value: 13.32
      range: [13.317, 13.332]
      source: >-
        and its control energy is also highly stable and low (approximately 13.317 → 13.332).
    smc:
      text: '≈37.5'
      source: In contrast, SMC requires much higher energy (~37.5)
    etasmc: {text: '≈8.26', source: *pert_eta}
    asmc: {text: '≈8.26', source: *pert_eta}
    fixed_time_smc:
      text: '≈33.7'
      source: and Fixed-Time also incurs significantly higher energy (~33.7).
