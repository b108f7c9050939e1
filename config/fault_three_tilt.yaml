# config/fault_three.yaml (the paper's three lose UAV 1's hook at t = 20 s) flown by the load-aware
# tilt law (load_control: law tilt; docs/load_control.md, "Two after a loss"): the two survivors
# restart the law on their re-planned frame with b = pair_kp e, which damps the pair's swing.
# With law: paper the load still swings 0.44 m 10 s after the loss; with this law 4 cm.
# This file is merged over paper.yaml key by key (docs/scenarios.md). Units SI, world frame NED.
name: fault_three_tilt
faults:
  - {uav: 1, at: 20.0, kind: release}
duration: 73.0              # fault_three.yaml's three laps: accelerate as the paper, cruise, decelerate
profile:
  - {gamma_start: 0.0,        gamma_end: 20.943951,  v_start: 0.5, v_end: 3.0}
  - {gamma_start: 20.943951,  gamma_end: 167.551608, v_start: 3.0, v_end: 3.0}
  - {gamma_start: 167.551608, gamma_end: 188.495559, v_start: 3.0, v_end: 0.0}
load_control:
  law: tilt
