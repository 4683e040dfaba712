# Gains shipped with the law (Controller.gain_file): a comparison's tuned gain set uses them where its
# directory has no example_pd.yaml. Chosen by hand: critically damped at 6 rad/s (kp = 6^2, kd = 2 * 6).
controller: example_pd
params:
  kp: 36.0
  kd: 12.0
