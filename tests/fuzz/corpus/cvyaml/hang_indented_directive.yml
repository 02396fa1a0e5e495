%YAML:1.0
---
 %YAML:1.0
):
  - ‹Œı¥ﬂ†≈ù1:!!opencv-matri