data: '<string length: <6>>'
---
