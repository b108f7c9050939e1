header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: ''
uav_id: 3
step: 41
force:
  x: 0.0
  y: 0.0
  z: -50.5
yaw_rate: -0.125
gamma_step: 40
---
