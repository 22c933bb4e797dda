<?xml version="1.0"?>
<opencv_storage>
<image_width>640</image_width>
<square_size>2.5000000000000001e-02</square_size>
<tiny>-2.2902516598725528e-06</tiny>
<camera_name>"left camera"</camera_name>
<M type_id="opencv-matrix">
  <rows>2</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    1.5000000000000000e+00 -2.2499999999999999e-07 3. 4.
    5. 6.1250000000000000e+12</data></M>
<nested>
  <a>1</a>
  <b>two</b>
</nested>
<list>
  1 2.5000000000000000e+00 three</list>
</opencv_storage>
