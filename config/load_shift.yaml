# The paper's Sec. VIII mission flown by the load-aware tilt law with its shift (issue 30;
# docs/load_control.md, "The shift"): each UAV also moves its reference by the load's error,
# s = -fade (shift_kp e_f + shift_kd de/dt), e_f the error less its slow part (share), and the
# integral is three times paper.yaml's, as the shift's phase margin allows. analysis/load_shift.py
# flies these gains: in the wind the load's error falls by a fifth to a half, and with real sensors
# the tension spread widens. Add a wind: section (config/wind.yaml's) to fly it in the air.
# This file is merged over paper.yaml key by key (docs/scenarios.md). Units SI, world frame NED.
name: paper_sec8_load_shift

load_control:
  law: tilt
  ki: 30.0                  # [1/s^3] (paper.yaml: 10)
  shift_kp: 3.0             # [m/m]
  shift_kd: 0.5             # [s]
