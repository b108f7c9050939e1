header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: ''
uav_id: 2
step: 41
gamma: 12.25
gamma_dot: 3.0
---
