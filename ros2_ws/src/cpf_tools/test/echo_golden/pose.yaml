position:
  x: 1.5
  y: 0.0
  z: -10.0
orientation:
  x: 0.0
  y: 0.0
  z: 0.0
  w: 1.0
---
