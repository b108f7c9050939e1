header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: ned
revision: 2
name: line
ids: '<sequence type: uint32, length: 3>'
edges_from: '<sequence type: uint32, length: 2>'
edges_to: '<sequence type: uint32, length: 2>'
algebraic_connectivity: 1.0
---
