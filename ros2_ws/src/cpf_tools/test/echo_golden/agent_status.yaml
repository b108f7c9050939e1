header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: ''
uav_id: 0
step: 0
state: 0
path_error: 0.0
yaw_error: 0.0
gamma: 0.0
gamma_dot: 0.0
eta: 0.0
v_tilde: 0.0
neighbors: []
neighbor_gamma_age: []
neighbor_stale: []
stale_steps: 0
ignored_gammas: 0
rejected_missions: 0
rejected_graphs: 0
rejected_states: 0
gammas_sent: 0
gammas_received: 0
gammas_dropped: 0
states_skipped: 0
command_latency: 0
command_age: 0
compute_time: 0.0
lost: []
transition: 0.0
phase: 0
phase_time: 0.0
phase_reason: ''
---
