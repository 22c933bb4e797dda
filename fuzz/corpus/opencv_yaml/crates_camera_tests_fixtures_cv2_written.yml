%YAML 1.2
---
image_width: 640
square_size: 0.025000000000000001
camera_name: left camera
M: !!opencv-matrix
   rows: 2
   cols: 3
   dt: d
   data: [ 1.5, -2.2499999999999999e-07, 3., 4., 5., 6125000000000 ]
I: !!opencv-matrix
   rows: 1
   cols: 3
   dt: i
   data: [ 1, 2, 3 ]
F: !!opencv-matrix
   rows: 1
   cols: 2
   dt: f
   data: [ 0.100000001, 0.200000003 ]
nested:
   a: 1
   b: two
list:
   - 1
   - 2.5
   - three
