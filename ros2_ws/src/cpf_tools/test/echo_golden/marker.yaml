header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: ''
ns: ''
id: 0
type: 0
action: 0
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
scale:
  x: 0.0
  y: 0.0
  z: 0.0
color:
  r: 0.0
  g: 0.0
  b: 0.0
  a: 0.0
lifetime:
  sec: 0
  nanosec: 0
frame_locked: false
points: []
colors: []
texture_resource: ''
texture:
  header:
    stamp:
      sec: 0
      nanosec: 0
    frame_id: ''
  format: ''
  data: []
uv_coordinates: []
text: ''
mesh_resource: ''
mesh_file:
  filename: ''
  data: []
mesh_use_embedded_materials: false
---
