image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [414.287922, 0.000000, 382.549277, 0.000000, 414.306025, 238.074173, 0.000000, 0.000000, 1.000000]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.273591, 0.068669, -0.000292, 0.000194, 0.000000]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.000000, 0.000000, 0.000000, 0.000000, 1.000000, 0.000000, 0.000000, 0.000000, 1.000000]
projection_matrix:
  rows: 3
  cols: 4
  data: [297.345123, 0.000000, 403.528968, 0.000000, 0.000000, 355.643585, 237.376862, 0.000000, 0.000000, 0.000000, 1.000000, 0.000000]
