#!/usr/bin/env python3
"""OpenCV reference for `sightline calibrate` (issue 5): fixtures, the demo rig file, timing.

Setup (once):
    python3 -m venv /work/venv && /work/venv/bin/pip install numpy opencv-python-headless

Run from the repository root:
    /work/venv/bin/python scripts/calib_opencv.py            # writes the fixture JSON + data/rig/opencv_reference_stereo.yml
    /work/venv/bin/python scripts/calib_opencv.py --time     # also times the whole OpenCV pipeline (single thread)
    /work/venv/bin/python scripts/calib_opencv.py --check-yaml FILE   # read a stereo YAML back with cv2.FileStorage

What it computes, on data/opencv-stereo-chessboard (13 pairs, 9x6 inner corners, 25 mm squares):
  findChessboardCorners (default flags ADAPTIVE_THRESH|NORMALIZE_IMAGE) + cornerSubPix 11x11,
  zero zone (-1,-1), criteria EPS|MAX_ITER 30 / 0.01; calibrateCamera with flags 0 per camera;
  stereoCalibrate with CALIB_FIX_INTRINSIC; stereoRectify (alpha -1, CALIB_ZERO_DISPARITY).
Object points: (x, y, 0) = (col * square, row * square, 0), row-major, as OpenCV's samples do.
"""
import argparse
import glob
import json
import os
import sys
import time

import cv2
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "data", "opencv-stereo-chessboard")
FIXTURE = os.path.join(ROOT, "crates", "calib", "tests", "fixtures", "opencv_stereo_chessboard.json")
RIG = os.path.join(ROOT, "data", "rig", "opencv_reference_stereo.yml")
W, H, SQUARE = 9, 6, 0.025
CRIT = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01)


def object_points():
    obj = np.zeros((W * H, 3), np.float32)
    for r in range(H):
        for c in range(W):
            obj[r * W + c] = (c * SQUARE, r * SQUARE, 0.0)
    return obj


def detect(path, win=5):
    img = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
    ok, corners = cv2.findChessboardCorners(img, (W, H))
    if not ok:
        return img, None
    corners = cv2.cornerSubPix(img, corners, (win, win), (-1, -1), CRIT)
    return img, corners


def pipeline(lefts, rights):
    obj = object_points()
    cl, cr, size = [], [], None
    for lp, rp in zip(lefts, rights):
        il, kl = detect(lp)
        ir, kr = detect(rp)
        size = il.shape[::-1]
        if kl is not None and kr is not None:
            cl.append(kl)
            cr.append(kr)
    objs = [obj] * len(cl)
    out = {}
    for name, pts in (("left", cl), ("right", cr)):
        rms, K, D, rvecs, tvecs, _, _, per_view = cv2.calibrateCameraExtended(objs, pts, size, None, None, flags=0)
        out[name] = dict(rms=rms, K=K, D=D, rvecs=rvecs, tvecs=tvecs, per_view=per_view.ravel())
    rms, K1, D1, K2, D2, R, T, E, F = cv2.stereoCalibrate(
        objs, cl, cr, out["left"]["K"].copy(), out["left"]["D"].copy(), out["right"]["K"].copy(), out["right"]["D"].copy(), size,
        flags=cv2.CALIB_FIX_INTRINSIC, criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-5))
    out["stereo"] = dict(rms=rms, R=R, T=T, E=E, F=F)
    return out, cl, cr, size


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--time", action="store_true", help="time the pipeline (best of 5, single thread)")
    ap.add_argument("--sightline", metavar="BIN", default=os.path.join(ROOT, "target", "release", "sightline"),
                    help="with --time: also time this sightline binary on the same images (default target/release/sightline)")
    ap.add_argument("--check-yaml", metavar="FILE", help="read a stereo YAML with cv2.FileStorage and print it")
    args = ap.parse_args()
    if args.check_yaml:
        fs = cv2.FileStorage(args.check_yaml, cv2.FILE_STORAGE_READ)
        if not fs.isOpened():
            sys.exit(f"cv2.FileStorage could not open {args.check_yaml}")
        for k in fs.root().keys():
            n = fs.getNode(k)
            if n.isInt() or n.isReal():
                print(k, "=", n.real())
            elif n.isString():
                print(k, "=", n.string())
            else:
                print(k, "=", n.mat().tolist())
        return

    cv2.setNumThreads(1)
    lefts = sorted(glob.glob(os.path.join(DATA, "left*.jpg")))
    rights = sorted(glob.glob(os.path.join(DATA, "right*.jpg")))
    out, cl, cr, size = pipeline(lefts, rights)

    views = []
    for i, (lp, rp) in enumerate(zip(lefts, rights)):
        views.append(dict(left=os.path.basename(lp), right=os.path.basename(rp),
                          left_corners=cl[i].reshape(-1, 2).tolist(), right_corners=cr[i].reshape(-1, 2).tolist(),
                          left_error=float(out["left"]["per_view"][i]), right_error=float(out["right"]["per_view"][i])))
    fixture = dict(
        generator="scripts/calib_opencv.py", cv2_version=cv2.__version__, numpy_version=np.__version__,
        board=[W, H], square=SQUARE, image_size=list(size), subpix_window=[11, 11],
        left=dict(rms=out["left"]["rms"], camera_matrix=out["left"]["K"].tolist(), dist=out["left"]["D"].ravel().tolist()),
        right=dict(rms=out["right"]["rms"], camera_matrix=out["right"]["K"].tolist(), dist=out["right"]["D"].ravel().tolist()),
        stereo=dict(rms=out["stereo"]["rms"], R=out["stereo"]["R"].tolist(), T=out["stereo"]["T"].ravel().tolist(),
                    E=out["stereo"]["E"].tolist(), F=out["stereo"]["F"].tolist(),
                    baseline_m=float(np.linalg.norm(out["stereo"]["T"]))),
        views=views,
    )
    R1, R2, P1, P2, Q, roi1, roi2 = cv2.stereoRectify(
        out["left"]["K"], out["left"]["D"], out["right"]["K"], out["right"]["D"], size,
        out["stereo"]["R"], out["stereo"]["T"], flags=cv2.CALIB_ZERO_DISPARITY, alpha=-1)
    fixture["rectify_alpha_m1"] = dict(R1=R1.tolist(), R2=R2.tolist(), P1=P1.tolist(), P2=P2.tolist(), Q=Q.tolist())
    R1, R2, P1, P2, Q, roi1, roi2 = cv2.stereoRectify(
        out["left"]["K"], out["left"]["D"], out["right"]["K"], out["right"]["D"], size,
        out["stereo"]["R"], out["stereo"]["T"], flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    fixture["rectify_alpha_0"] = dict(R1=R1.tolist(), R2=R2.tolist(), P1=P1.tolist(), P2=P2.tolist(), Q=Q.tolist())
    # Option variants on the same corners (calibrateCamera flags; stereo with joint refinement).
    obj = object_points()
    objs = [obj] * len(cl)
    variants = {}
    for name, flags in (("fix_aspect_ratio", cv2.CALIB_FIX_ASPECT_RATIO),
                        ("zero_tangent_fix_k3", cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K3)):
        for side, pts in (("left", cl), ("right", cr)):
            K0 = np.eye(3)  # FIX_ASPECT_RATIO takes fx/fy = 1 from this input matrix
            rms, K, D, _, _ = cv2.calibrateCamera(objs, pts, size, K0, None, flags=flags)
            variants[f"{name}_{side}"] = dict(flags=int(flags), rms=rms, camera_matrix=K.tolist(), dist=D.ravel().tolist())
    rms, K1, D1, K2, D2, R, T, E, F = cv2.stereoCalibrate(
        objs, cl, cr, out["left"]["K"].copy(), out["left"]["D"].copy(), out["right"]["K"].copy(), out["right"]["D"].copy(), size,
        flags=cv2.CALIB_USE_INTRINSIC_GUESS, criteria=(cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-5))
    variants["stereo_joint"] = dict(flags=int(cv2.CALIB_USE_INTRINSIC_GUESS), rms=rms, M1=K1.tolist(), D1=D1.ravel().tolist(),
                                    M2=K2.tolist(), D2=D2.ravel().tolist(), R=R.tolist(), T=T.ravel().tolist())
    fixture["variants"] = variants
    os.makedirs(os.path.dirname(FIXTURE), exist_ok=True)
    with open(FIXTURE, "w") as f:
        json.dump(fixture, f, indent=1)
    print(f"wrote {FIXTURE}")

    os.makedirs(os.path.dirname(RIG), exist_ok=True)
    fs = cv2.FileStorage(RIG, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", int(size[0]))
    fs.write("image_height", int(size[1]))
    for k, v in (("M1", out["left"]["K"]), ("D1", out["left"]["D"]), ("M2", out["right"]["K"]), ("D2", out["right"]["D"]),
                 ("R", out["stereo"]["R"]), ("T", out["stereo"]["T"]), ("E", out["stereo"]["E"]), ("F", out["stereo"]["F"])):
        fs.write(k, v)
    fs.release()
    print(f"wrote {RIG}")
    print(f"cv2 {cv2.__version__}: left rms {out['left']['rms']:.6f} right rms {out['right']['rms']:.6f} "
          f"stereo rms {out['stereo']['rms']:.6f} T {out['stereo']['T'].ravel()} baseline {np.linalg.norm(out['stereo']['T']):.6f} m")

    if args.time:
        best = 1e9
        for _ in range(5):
            t0 = time.perf_counter()
            pipeline(lefts, rights)
            best = min(best, time.perf_counter() - t0)
        print(f"OpenCV {cv2.__version__} full pipeline (13 pairs: detect+subpix, 2x calibrateCamera, stereoCalibrate), "
              f"1 thread, best of 5: {best:.3f} s")
        if os.path.exists(args.sightline):
            import subprocess
            import tempfile
            with tempfile.TemporaryDirectory() as tmp:
                cmd = [args.sightline, "calibrate", "--board", f"{W}x{H}", "--square", str(SQUARE),
                       "--left", os.path.join(DATA, "left*.jpg"), "--right", os.path.join(DATA, "right*.jpg"),
                       "--out", os.path.join(tmp, "stereo.yml"), "--json"]
                for label, extra in (("1 thread", ["--single-thread"]), ("rayon", [])):
                    best = 1e9
                    for _ in range(5):
                        t0 = time.perf_counter()
                        subprocess.run(cmd + extra, check=True, stdout=subprocess.DEVNULL)
                        best = min(best, time.perf_counter() - t0)
                    print(f"sightline calibrate ({label}, whole process incl. writing 4 files), best of 5: {best:.3f} s")
        else:
            print(f"(no sightline binary at {args.sightline}: build it with cargo build --release)")


if __name__ == "__main__":
    main()
