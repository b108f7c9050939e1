# A sweep (scripts/sweep.sh config/sweeps/radio.yaml; docs/sweeps.md): the paper's mission, its
# first 25 s (the start, the acceleration and 7 s of cruise), against the radio's delay and loss,
# three seeds of the link model each: 4 x 3 x 3 = 36 runs of the single-process loop.
name: radio
scenario: config/paper.yaml
duration: 25.0              # [s sim]
grid:
  comm.delay: [0.0, 0.1, 0.25, 0.5]   # [s]
  comm.loss: [0.0, 0.3, 0.5]          # probability of losing a gamma message
seeds:
  keys: [comm.seed]
  values: [1, 2, 3]
metrics: [coordination_error_max, path_error_max, tension_spread_cruise_max]
