header:
  stamp:
    sec: 0
    nanosec: 0
  frame_id: ned
revision: 2
name: line
ids:
- 1
- 2
- 3
edges_from:
- 1
- 2
edges_to:
- 2
- 3
algebraic_connectivity: 1.0
---
