#!/usr/bin/env python3
"""Peer check of the latency analysis (crates/control/src/latency.rs, docs/latency.md).

The Rust side derives each loop's characteristic polynomial in z (modified z-transform of the
zero-order-held integrator, one difference equation per law). This script does not use that
derivation: for every case it writes the loop as an explicit augmented state

    x_k = (p_k, v_{k-1}, ..., v_{k-M}, z_k, A_d,{k-1}, e_{k-1}, e_{k-2}),

steps it once with the laws exactly as printed (DISMC eqs. 12-16, 18 in the e- or literal
reading, Xu-Abidi, PI core without d_hat, the paper's and the textbook PID, SMC with its boundary
layer linearised) and the measurement read off the piecewise-linear head trajectory,

    p(kT - s) = p_k - T (v_{k-1} + ... + v_{k-d}) - a T v_{k-d-1},   s = (d + a) T,
    y = p(kT - tau_y),  A_d = p(kT - tau - delta) - p(kT - tau),  e = y - A_d,

extracts the state matrix column by column (the step is linear) and compares with Rust:
  1. the spectral radius: max |eig(A)| (numpy.linalg.eigvals) vs Rust's;
  2. every root of Rust's polynomial (numpy.roots of the printed coefficients) away from the
     origin is an eigenvalue of A: sigma_min(A - r I) / (1 + |A|) < 1e-9;
  3. numpy.roots' spectral radius of Rust's polynomial vs Rust's own root finder.

Set-up (once):   python3 -m venv /work/venv-latency && /work/venv-latency/bin/pip install numpy
Run:             cargo run -p sightline-control --example latency_table -- --peer /tmp/latency_cases.csv
                 /work/venv-latency/bin/python scripts/latency_roots.py /tmp/latency_cases.csv
"""

import csv
import math
import sys

import numpy as np


def law_step(spec, T):
    """Return step(x, ix, m, ad, v1) -> (v, updates) for the law named by `spec`."""
    parts = spec.split(":")
    kind = parts[0]

    if kind in ("dismc", "xu-abidi", "pi-core"):
        G = float(parts[1])
        literal = parts[2] == "literal"
        K = (T - 1.0) * G

        def step(x, ix, m, ad):
            z = x[ix["z"]]
            if kind == "dismc":
                dhat = ad - x[ix["adp"]]                       # eq. 16, measured A_d
            elif kind == "xu-abidi":
                dhat = x[ix["ep"]] + T * x[ix["v1"]] - m       # e_{k-1} + T J u_{k-1} - e_k
            else:
                dhat = 0.0                                     # PI core: no feed-forward
            x2 = 0.0 if literal else m                         # J+ A = 0 kills the literal x2
            v = -(x2 - dhat + z - T * G * m + K * m) / T       # eq. 18
            return v, {"z": z - T * G * m}                     # eq. 13
        return step

    if kind in ("pid-paper", "pid-textbook"):
        kp, ki, kd = map(float, parts[1:4])

        def step(x, ix, m, ad):
            e1, e2 = x[ix["e1"]], x[ix["e2"]]
            if kind == "pid-paper":   # Section 4 as printed
                w = kp * T * m + ki / T * (m - 2 * e1 + e2) + kd * (m - e1)
            else:
                w = kp * (m - e1) + ki * T * m + kd / T * (m - 2 * e1 + e2)
            return x[ix["v1"]] - w, {}
        return step

    if kind == "smc":
        q, eps, phi = map(float, parts[1:4])

        def step(x, ix, m, ad):
            # sat(e/phi) = e/phi inside the boundary layer; d_hat from the measured A_d.
            return -q * m - eps * m / phi + (ad - x[ix["adp"]]) / T, {}
        return step

    raise ValueError(f"unknown law spec {spec!r}")


def state_matrix(spec, T, tau, delta, tau_y):
    ages = [tau, tau + delta, tau_y]
    M = int(math.floor(max(ages))) + 2
    names = ["p"] + [f"v{j}" for j in range(1, M + 1)] + ["z", "adp", "ep", "e1", "e2"]
    ix = {k: i for i, k in enumerate(names)}
    law = law_step(spec, T)

    def p_at(x, s):
        d = int(math.floor(s))
        a = s - d
        return (x[ix["p"]] - T * sum(x[ix[f"v{j}"]] for j in range(1, d + 1))
                - a * T * x[ix[f"v{d + 1}"]])

    def step(x):
        y = p_at(x, tau_y)
        ad = p_at(x, tau + delta) - p_at(x, tau)
        m = y - ad
        v, upd = law(x, ix, m, ad)
        xn = np.zeros(len(names))
        xn[ix["p"]] = x[ix["p"]] + T * v
        xn[ix["v1"]] = v
        for j in range(2, M + 1):
            xn[ix[f"v{j}"]] = x[ix[f"v{j - 1}"]]
        xn[ix["z"]] = upd.get("z", 0.0)
        xn[ix["adp"]] = ad
        xn[ix["ep"]] = m
        xn[ix["e1"]] = m
        xn[ix["e2"]] = x[ix["e1"]]
        return xn

    n = len(names)
    return np.column_stack([step(np.eye(n)[i]) for i in range(n)])


def main(path):
    worst_rho = worst_root = worst_np = 0.0
    rows = 0
    failures = 0
    with open(path) as f:
        for r in csv.DictReader(f):
            rows += 1
            T = float(r["sample_time"])
            tau, delta, tau_y = float(r["latency"]), float(r["misalignment"]), float(r["output_age"])
            A = state_matrix(r["law"], T, tau, delta, tau_y)
            rho_aug = max(abs(np.linalg.eigvals(A)))
            rho_rust = float(r["spectral_radius"])
            coeffs = [float(c) for c in r["coeffs"].split()]
            roots = np.roots(coeffs[::-1]) if len(coeffs) > 1 else np.array([])
            rho_np = max(abs(roots)) if len(roots) else 0.0
            scale = 1.0 + np.linalg.norm(A, 2)
            root_res = 0.0
            for z in roots:
                if abs(z) < 1e-3:
                    continue
                s = np.linalg.svd(A - z * np.eye(A.shape[0]), compute_uv=False)[-1]
                root_res = max(root_res, s / scale)
            d_rho = abs(rho_aug - rho_rust)
            d_np = abs(rho_np - rho_rust)
            worst_rho, worst_root, worst_np = max(worst_rho, d_rho), max(worst_root, root_res), max(worst_np, d_np)
            ok = d_rho < 1e-9 and root_res < 1e-9 and d_np < 1e-9
            failures += not ok
            if not ok:
                print(f"MISMATCH {r['law']} T={T} tau={tau} delta={delta} tau_y={tau_y}: "
                      f"rho rust {rho_rust:.12f} aug {rho_aug:.12f} np.roots {rho_np:.12f}, "
                      f"root residual {root_res:.2e}")
    print(f"numpy {np.__version__}: {rows} cases, {failures} mismatches")
    print(f"max |rho_rust - rho_augmented_state| = {worst_rho:.2e}")
    print(f"max sigma_min(A - r I)/(1 + |A|) over Rust's roots = {worst_root:.2e}")
    print(f"max |rho_rust - rho_numpy.roots(rust coeffs)| = {worst_np:.2e}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "/tmp/latency_cases.csv"))
