<?xml version="1.0"?>
<opencv_storage>
<image_width>640</image_width>
<square_size>0.025000000000000001</square_size>
<camera_name>"left camera"</camera_name>
<M type_id="opencv-matrix">
  <rows>2</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    1.5 -2.2499999999999999e-07 3. 4. 5. 6125000000000</data></M>
<I type_id="opencv-matrix">
  <rows>1</rows>
  <cols>3</cols>
  <dt>i</dt>
  <data>
    1 2 3</data></I>
<F type_id="opencv-matrix">
  <rows>1</rows>
  <cols>2</cols>
  <dt>f</dt>
  <data>
    0.100000001 0.200000003</data></F>
<nested>
  <a>1</a>
  <b>two</b></nested>
<list>
  1 2.5 three</list>
</opencv_storage>
