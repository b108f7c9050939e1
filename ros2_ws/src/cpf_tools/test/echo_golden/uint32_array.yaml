layout:
  dim: []
  data_offset: 0
data:
- 4
- 5
---
