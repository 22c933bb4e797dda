%YAML:1.0
---
# OpenCV's sample stereo rig (data/rig/opencv_samples_stereo.yml) at a quarter of its resolution: the same
# R, T and distortion, focal lengths divided by 4, principal points mapped to the 160x120 pixel grid
# ((c + 0.5)/4 - 0.5). For the live-loop tests against the twin: 1/16 of the pixels to
# render, encode and segment, so the twin keeps up with 10 pairs/s on a loaded 2-core machine.
image_width: 160
image_height: 120
M1: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 133.20564899477637, 0., 85.24695672334174, 0., 133.23529069324707, 58.08745305030444, 0., 0., 1. ]
D1: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -2.8084969066589205e-01, 2.5110708683227314e-02,
       1.2166840462345468e-03, -1.3887602857561422e-04,
       1.6349785720308826e-01 ]
M2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 134.36304244326436, 0., 81.52108685486625, 0., 134.24231091033528, 61.84466004577277, 0., 0., 1. ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -2.9753868379407711e-01, 1.4961156106486712e-01,
       -7.6136653065240621e-04, 3.2435668031629476e-04,
       -6.5935406945138816e-02 ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 9.9998537079696292e-01, 3.7688505437457908e-03,
       3.8799429944109758e-03, -3.7422260725220730e-03,
       9.9996955931425879e-01, -6.8466187910360679e-03,
       -3.9056287692390188e-03, 6.8319990066260531e-03,
       9.9996903444731267e-01 ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ -8.3199689803870630e-02, 9.3070800322549890e-04,
       3.6386306185668234e-04 ]
