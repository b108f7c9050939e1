header:
  stamp:
    sec: 3
    nanosec: 0
  frame_id: ned
step: 7
dt: 0.01
mode: 0
uavs:
- id: 1
  pose:
    position:
      x: 0.0
      y: 0.0
      z: -12.6
    orientation:
      x: 0.0
      y: 0.0
      z: 0.0
      w: 1.0
  velocity:
    x: 0.0
    y: 0.0
    z: 0.0
  angular_velocity:
    x: 0.0
    y: 0.0
    z: 0.0
  cable_force:
    x: 0.0
    y: 0.0
    z: 0.0
  tension: 3.79
  taut: true
  constraint_residual: 0.0
  thrust: 0.0
  commanded_force:
    x: 0.0
    y: 0.0
    z: 0.0
  command_stale: false
  command_saturated: false
  external_force:
    x: 0.0
    y: 0.0
    z: 0.0
  gamma_step: 7
  command_latency: 0
  command_age: 0
  fault: 0
  released: false
  released_at: 0.0
  on_ground: false
  normal_force: 0.0
  contact_events: 0
  wind:
    x: 0.0
    y: 0.0
    z: 0.0
  drag_force:
    x: 0.0
    y: 0.0
    z: 0.0
- id: 2
  pose:
    position:
      x: 0.0
      y: 0.0
      z: 0.0
    orientation:
      x: 0.0
      y: 0.0
      z: 0.0
      w: 1.0
  velocity:
    x: 0.0
    y: 0.0
    z: 0.0
  angular_velocity:
    x: 0.0
    y: 0.0
    z: 0.0
  cable_force:
    x: 0.0
    y: 0.0
    z: 0.0
  tension: 0.0
  taut: false
  constraint_residual: 0.0
  thrust: 0.0
  commanded_force:
    x: 0.0
    y: 0.0
    z: 0.0
  command_stale: false
  command_saturated: false
  external_force:
    x: 0.0
    y: 0.0
    z: 0.0
  gamma_step: 0
  command_latency: 0
  command_age: 0
  fault: 0
  released: false
  released_at: 0.0
  on_ground: false
  normal_force: 0.0
  contact_events: 0
  wind:
    x: 0.0
    y: 0.0
    z: 0.0
  drag_force:
    x: 0.0
    y: 0.0
    z: 0.0
load:
  position:
    x: 0.0
    y: 0.0
    z: -10.0
  velocity:
    x: 0.0
    y: 0.0
    z: 0.0
  acceleration:
    x: 0.0
    y: 0.0
    z: 0.0
  external_force:
    x: 0.0
    y: 0.0
    z: 0.0
  on_ground: false
  sliding: false
  normal_force: 0.0
  friction_force:
    x: 0.0
    y: 0.0
    z: 0.0
  contact_events: 0
  wind:
    x: 0.0
    y: 0.0
    z: 0.0
  drag_force:
    x: 0.0
    y: 0.0
    z: 0.0
  orientation:
    x: 0.0
    y: 0.0
    z: 0.0
    w: 1.0
  angular_velocity:
    x: 0.0
    y: 0.0
    z: 0.0
slack_transitions: 0
rejected_commands: 0
saturated_commands: 0
stale_commands: 0
late_commands: 0
paced_steps: 0
model_breaks: 0
rejected_faults: 0
contact_events: 0
max_constraint_residual: 5.8e-09
finished: false
---
