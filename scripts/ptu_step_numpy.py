#!/usr/bin/env python3
"""Time the PTU step (A, J_A, J⁺, σ_min at one joint vector) in numpy, for comparison with
`cargo bench -p sightline-kinematics --bench kinematics` (`ptu_step`).

Set-up (once):   python3 -m venv /work/venv && /work/venv/bin/pip install numpy
Run:             /work/venv/bin/python scripts/ptu_step_numpy.py

Two numpy variants are timed:
- `pinv`: A and J_A from the paper's closed forms, J⁺ = np.linalg.pinv(J) (SVD), σ_min from
  np.linalg.svd — what a python-control/numpy user would typically write;
- `closed`: the same closed-form pseudo-inverse the Rust fast path uses, J⁺ = [c1ᵀ/s2²; c2ᵀ].
It also checks both against each other at θ = (1.2, 0.7) (the benchmark's input).
"""

import math
import timeit

import numpy as np


def step_pinv(t1, t2):
    s1, c1, s2, c2 = math.sin(t1), math.cos(t1), math.sin(t2), math.cos(t2)
    a = np.array([s1 * s2, -c1 * s2, c2])
    j = np.array([[s2 * c1, s1 * c2], [s1 * s2, -c1 * c2], [0.0, -s2]])
    jp = np.linalg.pinv(j)
    sigma = np.linalg.svd(j, compute_uv=False)[-1]
    return a, j, jp, sigma


def step_closed(t1, t2):
    s1, c1, s2, c2 = math.sin(t1), math.cos(t1), math.sin(t2), math.cos(t2)
    a = np.array([s1 * s2, -c1 * s2, c2])
    j = np.array([[s2 * c1, s1 * c2], [s1 * s2, -c1 * c2], [0.0, -s2]])
    jp = j.T / np.array([[s2 * s2], [1.0]])
    return a, j, jp, abs(s2)


def main():
    t = (1.2, 0.7)
    a1, j1, p1, s1 = step_pinv(*t)
    a2, j2, p2, s2 = step_closed(*t)
    assert np.allclose(p1, p2, atol=1e-14) and abs(s1 - s2) < 1e-14
    print(f"numpy {np.__version__}")
    for name, f in [("pinv (SVD)", step_pinv), ("closed form", step_closed)]:
        n = 20000
        best = min(timeit.repeat(lambda: f(*t), number=n, repeat=5)) / n
        print(f"PTU step, numpy {name:12s}: {best * 1e6:7.2f} µs")


if __name__ == "__main__":
    main()
