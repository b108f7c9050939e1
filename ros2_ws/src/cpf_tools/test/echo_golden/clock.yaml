clock:
  sec: 12
  nanosec: 500000000
---
