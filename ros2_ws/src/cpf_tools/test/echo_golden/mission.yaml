header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: ''
name: paper
revision: 1
path_kind: 0
path_origin:
  x: 0.0
  y: 0.0
  z: 0.0
path_radius: 10.0
path_heading: 0.0
path_length: 0.0
path_direction: 1
path_waypoints: []
profile:
- gamma_start: 0.0
  gamma_end: 0.0
  v_start: 0.0
  v_end: 0.0
gamma_end: 94.2
formation:
- uav_id: 0
  mu: 0.0
  l: 0.0
  wire_length: 0.0
  mass: 0.0
  drag:
    x: 0.0
    y: 0.0
    z: 0.0
  gamma0: 0.0
  attach:
    x: 0.0
    y: 0.0
    z: 0.0
- uav_id: 0
  mu: 0.0
  l: 0.0
  wire_length: 0.0
  mass: 0.0
  drag:
    x: 0.0
    y: 0.0
    z: 0.0
  gamma0: 0.0
  attach:
    x: 0.0
    y: 0.0
    z: 0.0
tilt_enabled: false
load_mass: 1.0
gravity: 9.81
load_heading_fixed: false
load_heading: 0.0
transition_time: 0.0
lost: []
ground: false
ground_height: 0.0
ground_friction: 0.0
pad_radius: 0.0
load_rest_height: 0.0
pickup_slack: 0.0
takeoff_time: 0.0
pretension_time: 0.0
lift_time: 0.0
lower_time: 0.0
release_time: 0.0
land_time: 0.0
rest_speed: 0.0
touch_depth: 0.0
lift_check: 0.0
phase_timeout: 0.0
set_down:
  x: 0.0
  y: 0.0
  z: 0.0
law: 0
load_kp: 0.0
load_kd: 0.0
load_ki: 0.0
load_filter: 0.0
load_max_bias: 0.0
load_min_tension: 0.0
load_delay: 0.0
load_rise: 0.0
load_dob: 0.0
load_share: 0.0
load_pair_kp: 0.0
load_pair_delay: 0.0
load_pair_ki: 0.0
load_swing_limit: 0.0
load_tension_yield: 0.0
load_shift_kp: 0.0
load_shift_kd: 0.0
sensor_seed: 0
sensor_position: 0.0
sensor_velocity: 0.0
sensor_tension: 0.0
sensor_tension_bias: 0.0
sensor_angle: 0.0
sensor_angle_bias: 0.0
sensor_position_time: 0.0
sensor_velocity_time: 0.0
kp: 0.0
kd: 0.0
k_psi: 0.0
k_eta: 0.0
k1: 30.0
k2: 30.0
comm_threshold: 0.001
comm_heartbeat: 0.0
comm_delay: 0.0
comm_loss: 0.0
comm_seed: 0
comm_link_from: []
comm_link_to: []
comm_link_delay: []
comm_link_loss: []
comm_link_jitter: []
comm_link_burst: []
comm_repeat: 0
comm_repeat_interval: 0.0
comm_jitter: 0.0
comm_burst: 0.0
comm_outage_uav: []
comm_outage_from: []
comm_outage_to: []
comm_outage_start: []
comm_outage_end: []
---
