# Losing a vehicle (docs/faults.md): six UAVs in a ring carry the paper's load round
# the paper's circle; UAV 3's hook releases at t = 20 s. The five survivors re-plan: evenly spread
# slots, the designed tensions for five, the ring closed over the gap (cpf_core.replan).
#   scripts/launch.sh --config config/fault_ring6.yaml --record runs/fault6
name: fault_ring6
uavs:
  count: 6
graph: ring
faults:
  - {uav: 3, at: 20.0, kind: release}
# three laps of the paper's circle, so that the team cruises at 3 m/s for well over 10 s after the
# loss (the paper's profile decelerates from 19 s on): accelerate as the paper, cruise, decelerate
duration: 73.0
profile:
  - {gamma_start: 0.0,        gamma_end: 20.943951,  v_start: 0.5, v_end: 3.0}
  - {gamma_start: 20.943951,  gamma_end: 167.551608, v_start: 3.0, v_end: 3.0}
  - {gamma_start: 167.551608, gamma_end: 188.495559, v_start: 3.0, v_end: 0.0}
