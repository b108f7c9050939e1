data: hello
---
