# Losing a vehicle (docs/faults.md): twelve UAVs in a ring lose UAV 4 at t = 15 s and
# UAV 9 at t = 25 s (hook releases); the team re-plans after each loss and completes with ten.
name: fault_ring12
uavs:
  count: 12
graph: ring
faults:
  - {uav: 4, at: 15.0, kind: release}
  - {uav: 9, at: 25.0, kind: release}
# three laps of the paper's circle, so that the team cruises at 3 m/s for well over 10 s after the
# loss (the paper's profile decelerates from 19 s on): accelerate as the paper, cruise, decelerate
duration: 73.0
profile:
  - {gamma_start: 0.0,        gamma_end: 20.943951,  v_start: 0.5, v_end: 3.0}
  - {gamma_start: 20.943951,  gamma_end: 167.551608, v_start: 3.0, v_end: 3.0}
  - {gamma_start: 167.551608, gamma_end: 188.495559, v_start: 3.0, v_end: 0.0}
