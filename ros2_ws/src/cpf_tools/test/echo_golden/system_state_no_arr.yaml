header:
  stamp:
    sec: 3
    nanosec: 0
  frame_id: ned
step: 7
dt: 0.01
mode: 0
uavs: '<sequence type: cpf_msgs/msg/UavState, length: 2>'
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
