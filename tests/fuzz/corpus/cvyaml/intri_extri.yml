%YAML:1.0
---
names:
  - "1"
  - cam_b
K_1: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [1000., 0., 640., 0., 1001., 360., 0., 0., 1.]
dist_1: !!opencv-matrix
  rows: 1
  cols: 5
  dt: d
  data: [-0.1, 0.01, 0.001, 0.002, 0.]
K_cam_b: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [800., 0., 320., 0., 800., 240., 0., 0., 1.]
dist_cam_b: !!opencv-matrix
  rows: 5
  cols: 1
  dt: d
  data: [0., 0., 0., 0., 0.]
H_cam_b: 480
W_cam_b: 640
