layout:
  dim:
  - label: x
    size: 3
    stride: 3
  data_offset: 0
data:
- 1.0
- 2.5
---
