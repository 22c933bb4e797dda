"""Reference output of OpenCV's YUYV -> RGB conversion for tests/decode.rs.

Run with opencv-python-headless + numpy:  python3 yuyv_opencv.py
Writes yuyv_512x64_opencv_rgb.png (lossless) next to this script. The input buffer is the
same formula as `yuyv_input()` in tests/decode.rs.
"""
import os

import cv2
import numpy as np

W, H = 512, 64
buf = np.zeros((H, W * 2), np.uint8)
for r in range(H):
    for p in range(W // 2):
        buf[r, 4 * p + 0] = p % 256                # Y0
        buf[r, 4 * p + 1] = (r * 4 + p) % 256      # U
        buf[r, 4 * p + 2] = (255 - p) % 256        # Y1
        buf[r, 4 * p + 3] = (r * 37 + 3 * p) % 256 # V
rgb = cv2.cvtColor(buf.reshape(H, W, 2), cv2.COLOR_YUV2RGB_YUYV)
out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "yuyv_512x64_opencv_rgb.png")
# imwrite expects BGR: store the RGB bytes as an RGB PNG.
cv2.imwrite(out, cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
print("opencv", cv2.__version__, "->", out)
