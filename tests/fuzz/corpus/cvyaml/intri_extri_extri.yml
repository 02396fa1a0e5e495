%YAML:1.0
---
R_1: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [0., 0., 1.5707963267948966]
Rot_1: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [0., -1., 0., 1., 0., 0., 0., 0., 1.]
T_1: !!opencv-matrix
  rows: 3
  cols: 1
  dt: d
  data: [1., 2., 3.]
Rot_cam_b: !!opencv-matrix
  rows: 3
  cols: 3
  dt: d
  data: [1., 0., 0., 0., -1., 0., 0., 0., -1.]
T_cam_b: !!opencv-matrix
  rows: 1
  cols: 3
  dt: d
  data: [0., 0., 5.]
