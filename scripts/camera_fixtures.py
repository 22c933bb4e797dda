#!/usr/bin/env python3
"""OpenCV reference fixtures for `sightline-camera` (issue 4, geometry half).

Setup (once):
    python3 -m venv /work/venv && /work/venv/bin/pip install numpy opencv-python-headless

Run from the repository root:
    /work/venv/bin/python scripts/camera_fixtures.py            # (re)writes crates/camera/tests/fixtures/opencv_camera.json
    /work/venv/bin/python scripts/camera_fixtures.py --check    # reads the files our writers produced
                                                                # (crates/camera/tests/fixtures/written_*) back with
                                                                # cv2.FileStorage and compares every value bit-exactly
    /work/venv/bin/python scripts/camera_fixtures.py --time     # times cv2.undistortPoints / projectPoints / triangulatePoints

The fixture holds, for three cameras (the left camera of data/opencv-stereo-chessboard/left_intrinsics.yml
(plumb bob, 5 coefficients), a rational 8-coefficient model, and the right camera of the demo rig):
  - random 3-D points (seeded) and their cv2.projectPoints pixels (rvec = tvec = 0),
  - a pixel grid over the whole image (incl. the corners) and cv2.undistortPoints of it with the default criteria
    (5 iterations) and with an explicit TermCriteria(COUNT|EPS, 100, 1e-15) (near-exact inverse),
and for the demo rig: random points, their pixels in both images, and
cv2.triangulatePoints(K1[I|0], K2[R|T]) of the undistortPoints(P=K) ideal pixels; and the real
chessboard corners of the 13 sample pairs (findChessboardCorners + cornerSubPix) with
cv2.triangulatePoints of them.
Numbers are written with repr() (17 significant digits: exact round trip of doubles).
"""
import argparse
import json
import os
import sys
import time

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FIX = os.path.join(ROOT, "crates", "camera", "tests", "fixtures")
OUT = os.path.join(FIX, "opencv_camera.json")
# The demo rig (data/rig/opencv_samples_stereo.yml, stereoCalibrate by OpenCV 5.1.0), frozen here so
# that regenerating data/rig does not invalidate the fixtures.
RIG = os.path.join(FIX, "opencv_samples_stereo.yml")


def read_camera(path, kkey, dkey):
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    k = fs.getNode(kkey).mat()
    d = fs.getNode(dkey).mat().reshape(-1)
    w = fs.getNode("image_width").real()
    h = fs.getNode("image_height").real()
    fs.release()
    return k, d, int(w) if w else 640, int(h) if h else 480


def cam_json(name, k, d, w, h):
    return {"name": name, "fx": k[0, 0], "fy": k[1, 1], "cx": k[0, 2], "cy": k[1, 2],
            "dist": [float(x) for x in d], "width": w, "height": h}


def camera_case(rng, name, k, d, w, h):
    # Points whose undistorted normalised coordinates cover the image (and a bit beyond the corners).
    n = 200
    z = rng.uniform(0.3, 5.0, n)
    xn = rng.uniform(-(k[0, 2] + 20) / k[0, 0], (w - k[0, 2] + 20) / k[0, 0], n)
    yn = rng.uniform(-(k[1, 2] + 20) / k[1, 1], (h - k[1, 2] + 20) / k[1, 1], n)
    pts = np.stack([xn * z, yn * z, z], axis=1)
    px, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), k, d)
    px = px.reshape(-1, 2)
    # Pixel grid, 17 x 13 over [0, w-1] x [0, h-1].
    gx, gy = np.meshgrid(np.linspace(0, w - 1, 17), np.linspace(0, h - 1, 13))
    grid = np.stack([gx.ravel(), gy.ravel()], axis=1).astype(np.float64)
    und5 = cv2.undistortPoints(grid.reshape(-1, 1, 2), k, d).reshape(-1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
    und_exact = cv2.undistortPoints(grid.reshape(-1, 1, 2), k, d, None, None, None, crit).reshape(-1, 2)
    return {"camera": cam_json(name, k, d, w, h),
            "points": pts.tolist(), "pixels": px.tolist(),
            "grid": grid.tolist(), "undistort_default": und5.tolist(), "undistort_iter100": und_exact.tolist()}


def rig_case(rng):
    path = RIG
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    k1, d1, k2, d2 = (fs.getNode(n).mat() for n in ("M1", "D1", "M2", "D2"))
    r, t = fs.getNode("R").mat(), fs.getNode("T").mat()
    fs.release()
    n = 100
    z = rng.uniform(0.4, 4.0, n)
    pts = np.stack([rng.uniform(-0.4, 0.4, n) * z, rng.uniform(-0.3, 0.3, n) * z, z], axis=1)
    pl, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), k1, d1)
    rvec, _ = cv2.Rodrigues(r)
    pr, _ = cv2.projectPoints(pts.reshape(-1, 1, 3), rvec, t, k2, d2)
    # Add pixel noise so that the linear and the refined methods differ.
    noise_l = rng.normal(0, 0.3, (n, 2))
    noise_r = rng.normal(0, 0.3, (n, 2))
    pl = pl.reshape(-1, 2) + noise_l
    pr = pr.reshape(-1, 2) + noise_r
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
    ul = cv2.undistortPoints(pl.reshape(-1, 1, 2), k1, d1, None, None, k1, crit).reshape(-1, 2)
    ur = cv2.undistortPoints(pr.reshape(-1, 1, 2), k2, d2, None, None, k2, crit).reshape(-1, 2)
    p1 = k1 @ np.hstack([np.eye(3), np.zeros((3, 1))])
    p2 = k2 @ np.hstack([r, t.reshape(3, 1)])
    x4 = cv2.triangulatePoints(p1, p2, ul.T.copy(), ur.T.copy())
    x3 = (x4[:3] / x4[3]).T
    return {"rig": os.path.relpath(path, ROOT), "points_true": pts.tolist(), "pixels_left": pl.tolist(), "pixels_right": pr.tolist(),
            "ideal_left": ul.tolist(), "ideal_right": ur.tolist(), "triangulate_points": x3.tolist()}


def chessboard_case():
    """Real corners: findChessboardCorners (9x6) + cornerSubPix (11x11 window, 30 it / 0.01) on the 13
    sample pairs, and cv2.triangulatePoints of their ideal pixels (undistortPoints P=K, 100 it.)
    through the demo rig. The board's squares are 25 mm (left_intrinsics.yml square_size)."""
    fs = cv2.FileStorage(RIG, cv2.FILE_STORAGE_READ)
    k1, d1, k2, d2 = (fs.getNode(n).mat() for n in ("M1", "D1", "M2", "D2"))
    r, t = fs.getNode("R").mat(), fs.getNode("T").mat()
    fs.release()
    p1 = k1 @ np.hstack([np.eye(3), np.zeros((3, 1))])
    p2 = k2 @ np.hstack([r, t.reshape(3, 1)])
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01)
    ucrit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-15)
    pairs = []
    for i in ["01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"]:
        cs = []
        for side in ("left", "right"):
            g = cv2.imread(os.path.join(ROOT, "data", "opencv-stereo-chessboard", f"{side}{i}.jpg"), cv2.IMREAD_GRAYSCALE)
            ok, c = cv2.findChessboardCorners(g, (9, 6))
            assert ok, (side, i)
            cs.append(cv2.cornerSubPix(g, c, (5, 5), (-1, -1), crit).reshape(-1, 2).astype(np.float64))
        ul = cv2.undistortPoints(cs[0].reshape(-1, 1, 2), k1, d1, None, None, k1, ucrit).reshape(-1, 2)
        ur = cv2.undistortPoints(cs[1].reshape(-1, 1, 2), k2, d2, None, None, k2, ucrit).reshape(-1, 2)
        x4 = cv2.triangulatePoints(p1, p2, ul.T.copy(), ur.T.copy())
        pairs.append({"pair": i, "left": cs[0].tolist(), "right": cs[1].tolist(),
                      "triangulate_points": (x4[:3] / x4[3]).T.tolist()})
    return {"pattern": [9, 6], "square_m": 0.025, "pairs": pairs}


def generate():
    rng = np.random.default_rng(20261212)
    k, d, w, h = read_camera(os.path.join(ROOT, "data", "opencv-stereo-chessboard", "left_intrinsics.yml"),
                             "camera_matrix", "distortion_coefficients")
    cases = [camera_case(rng, "left_intrinsics", k, d, w, h)]
    kr = np.array([[600.0, 0, 330.0], [0, 605.0, 245.0], [0, 0, 1]])
    dr = np.array([0.35, -0.12, 0.0015, -0.0008, 0.02, 0.62, -0.05, 0.06])
    cases.append(camera_case(rng, "rational", kr, dr, 640, 480))
    k2, d2, w2, h2 = read_camera(RIG, "M2", "D2")
    cases.append(camera_case(rng, "rig_right", k2, d2, w2, h2))
    doc = {"generator": "scripts/camera_fixtures.py", "opencv": cv2.__version__, "numpy": np.__version__,
           "cameras": cases, "stereo": rig_case(rng), "chessboard": chessboard_case()}
    with open(OUT, "w") as f:
        json.dump(doc, f, indent=None, separators=(",", ":"))
        f.write("\n")
    print(f"wrote {OUT} (OpenCV {cv2.__version__}, {os.path.getsize(OUT)} bytes)")
    write_cv2_files()
    write_ros_stereo()


def write_ros_stereo():
    """ROS stereo camera_info pair of the demo rig, from cv2.stereoRectify (alpha 0,
    CALIB_ZERO_DISPARITY), in the camera_calibration_parsers layout (ros_stereo_{left,right}.yaml)."""
    fs = cv2.FileStorage(RIG, cv2.FILE_STORAGE_READ)
    k1, d1, k2, d2 = (fs.getNode(n).mat() for n in ("M1", "D1", "M2", "D2"))
    r, t = fs.getNode("R").mat(), fs.getNode("T").mat()
    fs.release()
    r1, r2, p1, p2, q, _, _ = cv2.stereoRectify(k1, d1, k2, d2, (640, 480), r, t, flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    for side, k, d, rr, p in (("left", k1, d1, r1, p1), ("right", k2, d2, r2, p2)):
        def block(name, m):
            m = np.asarray(m, dtype=np.float64)
            rows, cols = (1, m.size) if m.ndim == 1 or 1 in m.shape and name == "distortion_coefficients" else m.shape
            return f"{name}:\n  rows: {rows}\n  cols: {cols}\n  data: [{', '.join(repr(float(v)) for v in m.reshape(-1))}]\n"
        text = (f"image_width: 640\nimage_height: 480\ncamera_name: demo_{side}\n" + block("camera_matrix", k)
                + "distortion_model: plumb_bob\n" + block("distortion_coefficients", d.reshape(-1))
                + block("rectification_matrix", rr) + block("projection_matrix", p))
        path = os.path.join(FIX, f"ros_stereo_{side}.yaml")
        with open(path, "w") as f:
            f.write(text)
        print(f"wrote {path}")


def write_cv2_files():
    """Files written by cv2.FileStorage itself, for the readers' tests (cv2_written.yml / .xml)."""
    m = np.array([[1.5, -2.25e-7, 3.0], [4.0, 5.0, 6.125e12]])
    for ext in ("yml", "xml"):
        path = os.path.join(FIX, f"cv2_written.{ext}")
        fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
        fs.write("image_width", 640)
        fs.write("square_size", 0.025)
        fs.write("camera_name", "left camera")
        fs.write("M", m)
        fs.write("I", np.array([[1, 2, 3]], dtype=np.int32))
        fs.write("F", np.array([[0.1, 0.2]], dtype=np.float32))
        fs.startWriteStruct("nested", cv2.FILE_NODE_MAP)
        fs.write("a", 1)
        fs.write("b", "two")
        fs.endWriteStruct()
        fs.startWriteStruct("list", cv2.FILE_NODE_SEQ)
        for v in (1, 2.5, "three"):
            fs.write("", v)
        fs.endWriteStruct()
        fs.release()
        print(f"wrote {path}")


def check():
    """Reads back the files sightline's writers produced (committed golden files) with cv2."""
    ok = True
    expect = json.load(open(os.path.join(FIX, "written_expected.json")))
    for fname in ("written_stereo.yml", "written_stereo.xml", "written_storage.yml", "written_storage.xml"):
        path = os.path.join(FIX, fname)
        if not os.path.exists(path):
            print(f"missing {path}")
            ok = False
            continue
        fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
        if not fs.isOpened():
            print(f"{fname}: cv2 cannot open")
            ok = False
            continue
        want = expect["stereo"] if "stereo" in fname else expect["storage"]
        for key, val in want.items():
            node = fs.getNode(key)
            if node.empty():
                print(f"{fname}: {key} missing")
                ok = False
                continue
            if isinstance(val, dict):  # matrix
                m = node.mat()
                got = m.reshape(-1).tolist()
                if list(m.shape[:2]) != [val["rows"], val["cols"]] or got != val["data"]:
                    print(f"{fname}: {key} differs: {m.shape} {got} vs {val}")
                    ok = False
            elif isinstance(val, str):
                if node.string() != val:
                    print(f"{fname}: {key}: {node.string()!r} != {val!r}")
                    ok = False
            elif isinstance(val, list):
                got = [node.at(i).real() if not node.at(i).isString() else node.at(i).string() for i in range(node.size())]
                if got != val:
                    print(f"{fname}: {key}: {got} != {val}")
                    ok = False
            else:
                if node.real() != val:
                    print(f"{fname}: {key}: {node.real()!r} != {val!r}")
                    ok = False
        fs.release()
        print(f"{fname}: read by cv2 {cv2.__version__}: {'OK' if ok else 'MISMATCH'}")
    sys.exit(0 if ok else 1)


def timing():
    """Per-point cost of OpenCV's undistortPoints / projectPoints / triangulatePoints, single thread,
    batched (1000 points per call, like the Rust benches) so the Python call overhead is amortised."""
    cv2.setNumThreads(1)
    rng = np.random.default_rng(1)
    path = RIG
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    k1, d1, k2, d2 = (fs.getNode(n).mat() for n in ("M1", "D1", "M2", "D2"))
    r, t = fs.getNode("R").mat(), fs.getNode("T").mat()
    fs.release()
    n = 1000
    z = rng.uniform(0.5, 3.0, n)
    pts = np.stack([rng.uniform(-0.4, 0.4, n) * z, rng.uniform(-0.3, 0.3, n) * z, z], axis=1).reshape(-1, 1, 3)
    px, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), k1, d1)
    rvec, _ = cv2.Rodrigues(r)
    pxr, _ = cv2.projectPoints(pts, rvec, t, k2, d2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    p1 = k1 @ np.hstack([np.eye(3), np.zeros((3, 1))])
    p2 = k2 @ np.hstack([r, t.reshape(3, 1)])

    def tri():
        ul = cv2.undistortPoints(px, k1, d1, None, None, k1)
        ur = cv2.undistortPoints(pxr, k2, d2, None, None, k2)
        return cv2.triangulatePoints(p1, p2, ul.reshape(-1, 2).T, ur.reshape(-1, 2).T)

    cases = [
        ("projectPoints", lambda: cv2.projectPoints(pts, np.zeros(3), np.zeros(3), k1, d1)),
        ("undistortPoints (default, 5 iterations)", lambda: cv2.undistortPoints(px, k1, d1)),
        ("undistortPoints (COUNT|EPS 100, 1e-12)", lambda: cv2.undistortPoints(px, k1, d1, None, None, None, crit)),
        ("undistortPoints x2 + triangulatePoints", tri),
    ]
    for name, fn in cases:
        reps = 200
        fn()
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        dt = (time.perf_counter() - t0) / reps / n
        print(f"{name}: {dt * 1e9:.1f} ns per point (batches of {n}), OpenCV {cv2.__version__}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--time", action="store_true")
    a = ap.parse_args()
    if a.check:
        check()
    elif a.time:
        timing()
    else:
        generate()
