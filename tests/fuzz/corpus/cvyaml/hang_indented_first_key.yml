%YAML:1.0s: 3
  cols:.0
)  - cam_b
K_1: !!opencv-matrix
  ro:
matri