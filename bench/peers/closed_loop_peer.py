"""A NumPy/SciPy peer of sc's closed-loop identification of EMPS (issue 17), run side by side.

What a competent Python user would write for the benchmark's methods:
- IDIM-LS: scipy's Butterworth (4th order, 100 Hz) forward-backward on q and the force, central
  differences, 0.1 s trimmed at each end, decimation by 5, samples at rest (|qd| < 1 % of the
  largest) left out, numpy.linalg.lstsq on [qdd, qd, sign(qd), 1];
- the closed loop: the EMPS law u_k = g kv (kp (q_ref - q_k) - (q_k - q_{k-2}) / (2 dt)) each
  sample, the axis integrated between samples by one RK4 step under the held force, Coulomb
  friction as f_c sign(qd) with a stick test (plain Python floats: the loop cannot be
  vectorised);
- IDIM-IV and DIDIM: the simulated record preprocessed like the measured one, the IV estimate
  (Z^T X)^-1 Z^T u, and the Gauss-Newton step p += (X_s^T X_s)^-1 X_s^T (u - u_s), iterated until
  no parameter moves by 1e-3 of its (white) standard error.

It times each method (best of --repeat) and, in the same run, `sc identify --method M --params
data/emps/emps_closed_loop.json` as a whole process, and prints the estimates side by side.

    python bench/peers/closed_loop_peer.py --sc target/release/sc [--repeat 3]
"""

import argparse
import json
import math
import pathlib
import subprocess
import tempfile
import time

import numpy as np
from scipy import signal

ROOT = pathlib.Path(__file__).resolve().parents[2]
G, KP, KV = 35.15065188248547, 160.18, 243.45


def load(name):
    d = np.genfromtxt(ROOT / "data" / "emps" / name, delimiter=",", names=True)
    return d["t"], d["q"], d["q_ref"], d["force"]


def preprocess(t, q, u):
    dt = (t[-1] - t[0]) / (len(t) - 1)
    sos = signal.butter(4, 100.0, fs=1.0 / dt, output="sos")
    qf = signal.sosfiltfilt(sos, q)
    uf = signal.sosfiltfilt(sos, u)
    qd = np.gradient(qf, dt)
    qdd = np.gradient(qd, dt)
    trim = int(round(0.1 / dt))
    keep = slice(trim, len(t) - trim, 5)
    return qf[keep], qd[keep], qdd[keep], uf[keep]


def regressor(qd, qdd):
    return np.column_stack([qdd, qd, np.sign(qd), np.ones_like(qd)])


def stderr(x, r):
    n, p = x.shape
    s2 = r @ r / (n - p)
    return np.sqrt(np.diag(s2 * np.linalg.inv(x.T @ x)))


def idim_ls(t, q, u):
    _, qd, qdd, uf = preprocess(t, q, u)
    moving = np.abs(qd) >= 0.01 * np.abs(qd).max()
    x = regressor(qd[moving], qdd[moving])
    p, *_ = np.linalg.lstsq(x, uf[moving], rcond=None)
    return p, moving


def simulate(p, t, q_ref, q0, qd0):
    m, fv, fc, f0 = (float(v) for v in p)
    n = len(t)
    dt = (t[-1] - t[0]) / (n - 1)
    q, qd = q0, qd0
    hist = [q0 - 2 * qd0 * dt, q0 - qd0 * dt]
    qs = np.empty(n)
    us = np.empty(n)

    def acc(v, u):
        if v > 0:
            return (u - fv * v - fc - f0) / m
        if v < 0:
            return (u - fv * v + fc - f0) / m
        d = u - f0
        return 0.0 if abs(d) <= fc else (d - math.copysign(fc, d)) / m

    for k in range(n):
        u = G * KV * (KP * (q_ref[k] - q) - (q - hist[-2]) / (2 * dt))
        hist.append(q)
        qs[k], us[k] = q, u
        k1v, k1a = qd, acc(qd, u)
        k2v = qd + 0.5 * dt * k1a
        k2a = acc(k2v, u)
        k3v = qd + 0.5 * dt * k2a
        k3a = acc(k3v, u)
        k4v = qd + dt * k3a
        k4a = acc(k4v, u)
        q_new = q + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        qd_new = qd + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        if qd != 0 and qd_new * qd < 0:  # stops within the step: held if friction can
            qd_new = 0.0 if abs(u - f0) <= fc else qd_new
        q, qd = q_new, qd_new
    return qs, us


def closed_loop_method(method, t, q, q_ref, u, tol=1e-3, max_iter=50):
    p, moving = idim_ls(t, q, u)
    _, qd, qdd, uf = preprocess(t, q, u)
    x = regressor(qd[moving], qdd[moving])
    y = uf[moving]
    qd0 = (q[1] - q[0]) / (t[1] - t[0])
    for it in range(1, max_iter + 1):
        qs, us = simulate(p, t, q_ref, q[0], qd0)
        _, qds, qdds, ufs = preprocess(t, qs, us)
        z = regressor(qds[moving], qdds[moving])
        if method == "idim-iv":
            new = np.linalg.solve(z.T @ x, z.T @ y)
            se = stderr(x, y - x @ new)
        else:
            new = p + np.linalg.solve(z.T @ z, z.T @ (y - ufs[moving]))
            se = stderr(z, y - ufs[moving])
        done = np.all(np.abs(new - p) <= tol * se)
        p = new
        if done:
            return p, it
    return p, max_iter


def best_of(repeat, f):
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sc", default=str(ROOT / "target" / "release" / "sc"))
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    load_secs, (t, q, q_ref, u) = best_of(a.repeat, lambda: load("emps_estimation.csv"))
    names = ["m", "f_v", "f_c", "f_0"]
    rows = []
    for method in ["idim-ls", "idim-iv", "didim"]:
        if method == "idim-ls":
            secs, (p, _) = best_of(a.repeat, lambda: idim_ls(t, q, u))
            iters = 0
        else:
            secs, (p, iters) = best_of(a.repeat, lambda: closed_loop_method(method, t, q, q_ref, u))
        with tempfile.TemporaryDirectory() as d:
            out = pathlib.Path(d) / "fit.json"
            cmd = [a.sc, "identify", "--method", method, "--params",
                   str(ROOT / "data/emps/emps_closed_loop.json"),
                   str(ROOT / "data/emps/emps_estimation.csv"), "--out", str(out)]
            sc_secs, _ = best_of(a.repeat, lambda: subprocess.run(cmd, check=True, capture_output=True))
            r = json.loads(out.read_text())
        sc_p = [r["estimates"][k] for k in names]
        rows.append((method, secs, iters, p, sc_secs, len(r.get("iterations", [])), sc_p, r["elapsed_s"]))
    print(f"peer: numpy.genfromtxt of the record takes {load_secs * 1e3:.1f} ms (not in the peer times below)")
    print("sc: every run with --params also simulates its estimate in closed loop once (`closed_loop`)")
    print()
    print("| method | peer time | peer iterations | sc whole process | sc inside | sc iterations | ratio | peer m, f_v, f_c, f_0 | sc m, f_v, f_c, f_0 |")
    print("|---|---|---|---|---|---|---|---|---|")
    for method, secs, iters, p, sc_secs, sc_it, sc_p, inside in rows:
        fmt = lambda v: ", ".join(f"{x:.3f}" for x in v)
        print(f"| {method} | {secs * 1e3:.1f} ms | {iters or '-'} | {sc_secs * 1e3:.1f} ms | "
              f"{inside * 1e3:.1f} ms | {sc_it or '-'} | {secs / sc_secs:.1f}x | {fmt(p)} | {fmt(sc_p)} |")


if __name__ == "__main__":
    main()
