#!/usr/bin/env python3
"""The strongest simple identification peer a competent NumPy user would write (issue 13),
timed side by side with `sc identify` on the same traces.

The peer, in three steps (the masses enter Eq. 35 linearly, r and l do not):
  1. a 10 x 10 grid over (r, l) in the search domain (cell centres, l > r);
  2. the masses by `np.linalg.lstsq` at every grid point (columns X_j = dE/dm_j);
  3. `scipy.optimize.least_squares` over (m1, m2, m3, r, l) from the best grid point.

Its time is measured in-process from reading the CSV to the estimate (NumPy and SciPy already
imported), the way a user inside Python would see it; sc's is the whole process (spawn, CSV,
derivatives, fit, re-simulation, JSON on standard output), measured by wall clock around
`subprocess.run`, and the `elapsed_s` it reports around the fit. Where this Python has the
wheel (`slidercrank`), its `identify(path, slider=False)` is timed in-process too, as the peer
is. The tools take turns, one run each a round, and every timing is the fastest of `--repeat`
rounds.

    python bench/peers/varpro_peer.py [--sc target/release/sc] [--repeat 20] [--in-place] [TRACE.csv ...]

sc is timed from a copy of the binary in a temporary directory, as an installed binary is
(`cargo install` copies it). The linker's own fresh file is cached by the kernel in small
pages, and on the 2-core VM of BENCHMARKS.md (Linux 7.3, ext4) every process started from it
took 0.4-0.9 ms longer than one started from a copy, until the page cache was dropped; then
both took the same. `--in-place` times the file itself.

Without traces it makes the two of the issue: the paper's const-current run (data/paper_sec52.csv)
and a 2001-sample chirp of the paper's mechanism (written to a temporary directory by
`sc simulate`). Prints one Markdown table and the ratios.
"""

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import savgol_filter

REPO = Path(__file__).resolve().parents[2]
PAPER = {"m1": 0.232, "m2": 0.332, "m3": 0.6, "r": 0.03, "l": 0.217}
MOTOR = {"kt": 0.5652, "jm": 6.7e-5, "bm": 1.43e-2}
LOAD = {"f_b": 0.1, "f_e": 0.0}
G = 9.81
BOUNDS = {"r": (0.0, 0.1), "l": (0.0, 1.0), "m": (0.0, 1.0)}


def read(path):
    """t, theta, omega, alpha, iq from a trace CSV; omega/alpha by Savitzky-Golay if absent."""
    data = np.genfromtxt(path, delimiter=",", names=True, comments="#")
    names = data.dtype.names
    t, theta, iq = data["t"], data["theta"], data["iq"]
    dt = float(np.median(np.diff(t)))
    if "omega" in names and "alpha" in names:
        return theta, data["omega"], data["alpha"], iq
    omega = savgol_filter(theta, 9, 3, deriv=1, delta=dt)
    alpha = savgol_filter(theta, 9, 3, deriv=2, delta=dt)
    return theta, omega, alpha, iq


class Peer:
    """Eq. 35's equation error, vectorised over samples, and linear in the masses."""

    def __init__(self, theta, omega, alpha, iq):
        self.s, self.c = np.sin(theta), np.cos(theta)
        self.w, self.a = omega, alpha
        self.sgn = np.sign(omega)
        self.y = MOTOR["kt"] * iq - MOTOR["bm"] * omega - MOTOR["jm"] * alpha

    def columns(self, r, l):
        """X (n, 3) of the masses and the known part y (n,) with E = X m - y."""
        s, c, w2, a = self.s, self.c, self.w**2, self.a
        rs, rc, ll = r * s, r * c, l * l
        root = np.sqrt(ll - rs * rs)
        k = rc / root
        kp = -(ll - r * r) * rs / root**3
        xb1 = -rs * (1 + k)
        xb2 = -rc * (1 + k) - rs * kp
        x21, x22 = -rs * (1 + 0.5 * k), -rc * (1 + 0.5 * k) - 0.5 * rs * kp
        y21, y22 = 0.5 * rc, -0.5 * rs
        col1 = 0.5 * r * r * a
        col2 = (x21**2 + y21**2 + ll * k * k / 12) * a + (x21 * x22 + y21 * y22 + ll * k * kp / 12) * w2
        col2 = col2 + 0.5 * G * rc
        col3 = xb1**2 * a + xb1 * xb2 * w2
        y = self.y + LOAD["f_e"] * xb1 - LOAD["f_b"] * np.abs(xb1) * self.sgn
        return np.column_stack([col1, col2, col3]), y

    def residuals(self, x):
        m, r, l = x[:3], x[3], x[4]
        X, y = self.columns(r, l)
        return X @ m - y


def fit(path):
    peer = Peer(*read(path))
    best = None
    (r_lo, r_hi), (l_lo, l_hi) = BOUNDS["r"], BOUNDS["l"]
    for r in r_lo + (np.arange(10) + 0.5) / 10 * (r_hi - r_lo):
        for l in l_lo + (np.arange(10) + 0.5) / 10 * (l_hi - l_lo):
            if l <= r:
                continue
            X, y = peer.columns(r, l)
            m, *_ = np.linalg.lstsq(X, y, rcond=None)
            sse = float(np.sum((X @ m - y) ** 2))
            if best is None or sse < best[0]:
                best = (sse, np.array([*m, r, l]))
    x0 = np.clip(best[1], [0, 0, 0, 1e-6, 1e-6], [1, 1, 1, 0.1, 1])
    res = least_squares(peer.residuals, x0, bounds=([0, 0, 0, 1e-6, 1e-6], [1, 1, 1, 0.1, 1]), x_scale="jac")
    return dict(zip(["m1", "m2", "m3", "r", "l"], res.x)), res.nfev


def worst(estimate):
    return max(abs(estimate[k] - v) / v for k, v in PAPER.items())


def best_of_interleaved(repeat, runs):
    """Each callable of `runs` once a round, `repeat` rounds: the fastest time of each and its
    last result. Taking turns puts every tool in the same phases of a machine whose speed
    moves by up to 2x within seconds (a shared VM), which timing one tool's runs after the
    other's does not."""
    times = [[] for _ in runs]
    outs = [None] * len(runs)
    for _ in range(repeat):
        for k, run in enumerate(runs):
            t0 = time.perf_counter()
            outs[k] = run()
            times[k].append(time.perf_counter() - t0)
    return [(min(t), o) for t, o in zip(times, outs)]


def main():
    try:  # the wheel, where this Python has it: timed in-process beside the peer
        import slidercrank as wheel
    except ImportError:
        wheel = None
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("traces", nargs="*")
    ap.add_argument("--sc", default=str(REPO / "target" / "release" / "sc"))
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--in-place", action="store_true",
                    help="time the sc binary where it is, not a copy of it (see above)")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp()
    given = args.sc
    if not args.in_place:
        args.sc = str(Path(tmp) / Path(given).name)
        shutil.copy2(given, args.sc)
    traces = [Path(t) for t in args.traces]
    if not traces:
        chirp = Path(tmp) / "paper_chirp.csv"
        subprocess.run(
            [args.sc, "simulate", "--input", "chirp:amp=0.6,f0=0.2,f1=3", "--t-end", "2", "--out", str(chirp)],
            check=True, capture_output=True,
        )
        traces = [REPO / "data" / "paper_sec52.csv", chirp]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"Python {platform.python_version()}, NumPy {np.__version__}; {time.strftime('%Y-%m-%d %H:%M:%S')}")
    print(f"sc: {given}" + (" (timed in place)" if args.in_place else " (timed from a copy, as installed)"))
    print()
    print("| trace | tool | time, ms | worst rel. error | evaluations |")
    print("|---|---|---|---|---|")
    ratios = []
    for tr in traces:
        # The JSON comes back on a pipe, as the peer's result stays in memory: `--out FILE`
        # would add the atomic write's fsync (about 1.4 ms on a 2-core VM).
        cmd = [args.sc, "identify", str(tr), "--no-slider", "--no-progress"]
        inside = []

        def run_sc():
            done = subprocess.run(cmd, check=True, capture_output=True)
            report = json.loads(done.stdout)
            inside.append(report["elapsed_s"])
            return report

        runs = [lambda: fit(tr), run_sc]
        if wheel is not None:
            # In-process like the peer: the wheel's identify from the CSV path.
            runs.append(lambda: wheel.identify(str(tr), slider=False))
        timed = best_of_interleaved(args.repeat, runs)
        t_peer, (est, nfev) = timed[0]
        t_sc, rep = timed[1]
        inside = min(inside)
        print(f"| {tr.name} | NumPy grid + lstsq + least_squares (in-process) | {t_peer*1e3:.2f} | {worst(est):.1e} | 100 grid + {nfev} |")
        print(f"| {tr.name} | `sc identify --no-slider` (whole process) | {t_sc*1e3:.2f} | {worst(rep['estimate']):.1e} | {rep['evaluations']} |")
        print(f"| {tr.name} | sc, `elapsed_s` (the fit) | {inside*1e3:.2f} | | |")
        t_wheel = None
        if wheel is not None:
            t_wheel, res = timed[2]
            print(f"| {tr.name} | `slidercrank.identify(path, slider=False)` (in-process) | {t_wheel*1e3:.2f} | {worst(res['estimate']):.1e} | {res['evaluations']} |")
        ratios.append((tr.name, t_peer / t_sc, t_peer / inside, t_wheel and t_peer / t_wheel))
    print()
    for name, whole, inside, in_wheel in ratios:
        line = f"{name}: peer / sc whole process = {whole:.1f}x, peer / sc fit = {inside:.1f}x"
        if in_wheel:
            line += f", peer / wheel (both in-process) = {in_wheel:.1f}x"
        print(line)


if __name__ == "__main__":
    sys.exit(main())
