# Losing a vehicle (docs/faults.md): four UAVs, every one talking to every other;
# UAV 2's agent stops answering at t = 20 s (a crashed computer). Its vehicle holds its last
# command until its failsafe releases the hook (uavs.failsafe_timeout); then the three survivors re-plan.
name: fault_complete4
uavs:
  count: 4
graph: complete
faults:
  - {uav: 2, at: 20.0, kind: agent_dies}
# three laps of the paper's circle, so that the team cruises at 3 m/s for well over 10 s after the
# loss (the paper's profile decelerates from 19 s on): accelerate as the paper, cruise, decelerate
duration: 73.0
profile:
  - {gamma_start: 0.0,        gamma_end: 20.943951,  v_start: 0.5, v_end: 3.0}
  - {gamma_start: 20.943951,  gamma_end: 167.551608, v_start: 3.0, v_end: 3.0}
  - {gamma_start: 167.551608, gamma_end: 188.495559, v_start: 3.0, v_end: 0.0}
