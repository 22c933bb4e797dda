#!/usr/bin/env python3
"""The paper's closed loop in numpy: an independent re-implementation of one closed-loop step
(FK + J + pseudo-inverse + DISMC + physical plant) and of the whole paper experiment, to
(1) time the same step as `cargo bench -p sightline-sim --bench closed_loop`, and
(2) cross-check the golden traces `crates/sim/tests/fixtures/paper_physical_{dismc,pid}.csv`.

Set-up (once):   python3 -m venv /work/venv && /work/venv/bin/pip install numpy
Run:             /work/venv/bin/python scripts/closed_loop_numpy.py

Everything follows docs/control.md: PTU A = [s1 s2, -c1 s2, c2], J from Section 4, J+ in closed
form with the kinematics crate's adaptive damping near sin(theta2) = 0 (eps = lambda_max = 0.05),
e-reading DISMC (z0 = -e0, dhat0 = 0, K = (T-1)G), the paper's PID, the paper's gamma_k acting as
J+ gamma, and the default target path `lissajous-2m`. Like `crates/sim/scenarios/paper.toml`
(`position_limits = false`, `velocity_limits = false`: the paper's PTU has no joint limits) the
joints are not limited; the per-step bounds, clamping and anti-windup of the Rust loop are
modelled anyway (they reduce to +-inf here), so setting POSITION_LIMITS / VELOCITY_LIMITS to True
models the PTU preset's limits (pan +-pi, tilt +-pi/2, 5 rad/s).
"""

import math
import pathlib
import timeit

import numpy as np

T = 0.22
STEPS = 45
G = -0.5
KP, KI, KD = 15.0, 0.5, 1.0
POSITION_LIMITS = False   # paper.toml: position_limits = false
VELOCITY_LIMITS = False   # paper.toml: velocity_limits = false
PTU_LIMITS = [(-math.pi, math.pi, 5.0), (-math.pi / 2, math.pi / 2, 5.0)]
INF = math.inf
LIMITS = [(lo if POSITION_LIMITS else -INF, hi if POSITION_LIMITS else INF,
           v if VELOCITY_LIMITS else INF) for lo, hi, v in PTU_LIMITS]
EPS, LMAX = 0.05, 0.05


def ptu(t1, t2):
    s1, c1, s2, c2 = math.sin(t1), math.cos(t1), math.sin(t2), math.cos(t2)
    a = np.array([s1 * s2, -c1 * s2, c2])
    j = np.array([[s2 * c1, s1 * c2], [s1 * s2, -c1 * c2], [0.0, -s2]])
    sig = abs(s2)
    lam2 = 0.0 if sig >= EPS else LMAX * LMAX * (1.0 - (sig / EPS) ** 2)
    jp = np.array([j[:, 0] / (s2 * s2 + lam2), j[:, 1] / (1.0 + lam2)])
    return a, j, jp


def gamma(k):
    kt = k * T
    return np.array([0.5, 0.2 + 0.3 * math.sin(math.pi * kt), -3.0 + 0.2 * math.cos(kt)])


def target(t):
    s, c = math.sin(math.pi / 3), math.cos(math.pi / 3)
    a0, h, v = np.array([s, 0.0, c]), np.array([0.0, 1.0, 0.0]), np.array([c, 0.0, -s])
    return (2.0 * a0 + 0.25 * math.cos(2 * math.pi * t / 8) * h
            + 0.12 * math.sin(2 * math.pi * t / 5) * v + 0.10 * math.sin(2 * math.pi * t / 10) * a0)


def bounds(theta):
    lo, hi = [], []
    for th, (lower, upper, vmax) in zip(theta, LIMITS):
        h = min(vmax, (upper - th) / T)
        lo.append(min(max(-vmax, (lower - th) / T), h))
        hi.append(h)
    return np.array(lo), np.array(hi)


class Dismc:
    def __init__(self):
        self.z = None
        self.ad_prev = None

    def step(self, e, ad, jp, lo, hi):
        if self.z is None:
            self.z = -e
            dhat = np.zeros(3)
        else:
            dhat = ad - self.ad_prev
        k = (T - 1.0) * G
        u = -(jp @ (e - dhat + self.z - T * G * e + k * e)) / T
        uc = np.clip(u, lo, hi)
        s, z = e + self.z, self.z.copy()
        if np.array_equal(uc, u):
            self.z = self.z - T * G * e
        self.ad_prev = ad
        return uc, s, z


class Pid:
    def __init__(self):
        self.e1 = np.zeros(3)
        self.e2 = np.zeros(3)
        self.u = np.zeros(2)

    def step(self, e, ad, jp, lo, hi):
        v = KP * T * e + KI / T * (e - 2 * self.e1 + self.e2) + KD * (e - self.e1)
        u = np.clip(self.u - jp @ v, lo, hi)
        self.u, self.e2, self.e1 = u, self.e1, e
        return u, None, None


def run(ctrl):
    theta = np.array([math.pi / 2, math.pi / 3])
    rows = []
    for k in range(STEPS + 1):
        a, j, jp = ptu(*theta)
        ad = target(k * T)
        ad = ad / np.linalg.norm(ad)
        e = a - ad
        if k == STEPS:
            rows.append((theta.copy(), e, None))
            break
        lo, hi = bounds(theta)
        u, s, z = ctrl.step(e, ad, jp, lo, hi)
        rows.append((theta.copy(), e, u))
        nxt = theta + T * (u + jp @ gamma(k))
        theta = np.array([min(max(x, l[0]), l[1]) for x, l in zip(nxt, LIMITS)])
    return rows


def one_step(state, ctrl, ad, k):
    """FK + J + J+ + DISMC + plant, the step the Rust benchmark times."""
    theta = state
    a, j, jp = ptu(*theta)
    lo, hi = bounds(theta)
    u, _, _ = ctrl.step(a - ad, ad, jp, lo, hi)
    nxt = theta + T * (u + jp @ gamma(k))
    state[0] = min(max(nxt[0], LIMITS[0][0]), LIMITS[0][1])
    state[1] = min(max(nxt[1], LIMITS[1][0]), LIMITS[1][1])


def compare(rows, path):
    lines = path.read_text().strip().splitlines()
    header = lines[0].split(",")
    idx = {h: i for i, h in enumerate(header)}
    worst = 0.0
    for (theta, e, u), line in zip(rows, lines[1:]):
        cells = line.split(",")
        got = [float(cells[idx[c]]) for c in ("theta_1", "theta_2", "e_x", "e_y", "e_z")]
        want = list(theta) + list(e)
        if u is not None:
            got += [float(cells[idx["u_1"]]), float(cells[idx["u_2"]])]
            want += list(u)
        worst = max(worst, max(abs(g - w) for g, w in zip(got, want)))
    return worst, len(lines) - 1


def main():
    root = pathlib.Path(__file__).resolve().parent.parent
    fixtures = root / "crates/sim/tests/fixtures"
    for name, ctrl in (("dismc", Dismc()), ("pid", Pid())):
        rows = run(ctrl)
        worst, n = compare(rows, fixtures / f"paper_physical_{name}.csv")
        print(f"{name}: {n} rows, max |numpy - Rust golden| over theta, e, u = {worst:.3e}")

    ctrl = Dismc()
    state = np.array([math.pi / 2, math.pi / 3])
    ad = target(0.0) / np.linalg.norm(target(0.0))
    counter = [0]

    def stmt():
        one_step(state, ctrl, ad, counter[0])
        counter[0] += 1

    n = 20000
    best = min(timeit.repeat(stmt, number=n, repeat=5)) / n
    print(f"numpy {np.__version__}: one closed-loop step (FK + J + J+ + DISMC + plant) = {best * 1e6:.2f} us")

    def experiment():
        run(Dismc())
        run(Pid())

    best = min(timeit.repeat(experiment, number=20, repeat=3)) / 20
    print(f"numpy {np.__version__}: whole paper experiment (DISMC + PID, 45 steps each) = {best * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
