%YAML:1.0
---
image_width: 640
square_size: 2.5000000000000001e-02
tiny: -2.2902516598725528e-06
camera_name: "left camera"
M: !!opencv-matrix
   rows: 2
   cols: 3
   dt: d
   data: [ 1.5000000000000000e+00, -2.2499999999999999e-07, 3., 4., 5.,
       6.1250000000000000e+12 ]
nested:
   a: 1
   b: "two"
list:
   - 1
   - 2.5000000000000000e+00
   - "three"
