#!/usr/bin/env python3
"""Peer comparison of sc's identification in one run, on one trace and one fitness.

The problem is the paper's Table 1 case: the Sec. 5.2 trace (data/paper_sec52.csv: iq = 0.4 A,
2 s at 1 ms, 2001 samples, noise-free, alpha exact), the motor and load known (Kt, Jm, Bm,
F_B = 0.1 N Coulomb opposing the slider, F_E = 0, g = 9.81), and m1, m2, m3, r, l free in the
paper's domains (masses 0-1 kg, r 0-0.1 m, l 0-1 m). Every method minimises the same
equation-error sum of squares SSE = sum_i E_i^2 (Eq. 36-37), which this script transcribes in
NumPy from docs/physics.md#equation-of-motion and checks against sc before timing anything:

  (a) SciPy's differential_evolution on the NumPy SSE (default settings, polish=True), and with
      tol tightened until every parameter is within 1e-3 (relative), if the default is not;
  (b) a NumPy implementation of the paper's RGA (Sec. 3.1: population 200, 100 generations,
      roulette wheel on D/SSE, arithmetic crossover p_c = 1 with one alpha per gene, uniform
      mutation p_m = 0.08, next population = best of parents + offspring), fixed numpy seed;
  (c) the sc CLI, `sc identify --rga` and `--method rga-paper` (wall time including process
      start, and the `elapsed_s` the CLI measures around the identification);
  (d) the wheel, `slidercrank.identify(..., method="rga")` and `method="rga-paper"`.

sc runs with `--no-slider` / `slider=False` in the comparison, so that it uses the same
information as the peers (the crank channels and iq); by default sc also fits the trace's slider
channels x_b, v_b, which are shown in extra rows. Then, unless --no-scaling: sc's rga-paper with
1 and 2 rayon threads, at 2001 and 4002 samples (the trace passed twice), and the NumPy fitness
cost per sample.

Run from the repository root inside the project venv:

    cargo build --release -p sc-cli
    .venv/bin/pip install .          # the wheel, release build
    .venv/bin/pip install scipy
    .venv/bin/python bench/peers/peers.py [--repeat 2] [--json out.json]
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
TRACE = REPO / "data" / "paper_sec52.csv"
NAMES = ["m1", "m2", "m3", "r", "l"]
TRUTH = np.array([0.232, 0.332, 0.600, 0.030, 0.217])
BOUNDS = [(0.0, 1.0), (0.0, 1.0), (0.0, 1.0), (0.0, 0.1), (0.0, 1.0)]
LO = np.array([b[0] for b in BOUNDS])
HI = np.array([b[1] for b in BOUNDS])
# A point away from the optimum, for checking the NumPy SSE against sc's.
PERTURBED = TRUTH * np.array([1.10, 0.90, 1.05, 1.02, 0.97])
TARGET = 1e-3  # worst relative parameter error to reach
CHUNK = 16  # parameter vectors evaluated together by EquationError.sse_batch


def fail(message, code=2):
    print(f"peers.py: {message}", file=sys.stderr)
    sys.exit(code)


try:
    import scipy
    from scipy.optimize import differential_evolution
except ImportError:
    fail(
        f"scipy is not installed in this Python ({sys.executable}).\n"
        "  Install it into the project venv:  .venv/bin/pip install scipy\n"
        "  then run:                          .venv/bin/python bench/peers/peers.py"
    )
try:
    import slidercrank as sc
except ImportError:
    fail(
        f"the slidercrank wheel is not installed in this Python ({sys.executable}).\n"
        "  Build and install it (release):  .venv/bin/pip install .   (from the repository root)"
    )


# --- the equation error in NumPy ------------------------------------------------------------------


class EquationError:
    """The residual of Eq. 35 on the trace's samples, vectorised over samples and over a batch
    of parameter vectors [m1, m2, m3, r, l] (the motor and load are known)."""

    def __init__(self, path, params):
        data = np.genfromtxt(path, delimiter=",", names=True)
        theta = data["theta"]
        self.n = len(theta)
        self.sin = np.sin(theta)[None, :]
        self.cos = np.cos(theta)[None, :]
        self.w = data["omega"][None, :]
        self.w2 = self.w**2
        self.alpha = data["alpha"][None, :]
        self.sgn = np.sign(self.w)  # sgn(0) = 0, as sc's fast path
        m, load = params["motor"], params["load"]
        self.kt, self.jm, self.bm = m["kt"], m["jm"], m["bm"]
        self.f_b, self.f_e, self.g = load["f_b"], load["f_e"], params["g"]
        self.kt_iq = self.kt * data["iq"][None, :]

    def residuals(self, x):
        """E_i for each row of x (shape (k, 5)) -> shape (k, n); rows must be valid."""
        x = np.atleast_2d(x)
        m1, m2, m3, r, l = (x[:, j, None] for j in range(5))
        s, co = self.sin, self.cos
        rs, rc, ll = r * s, r * co, l * l
        c = np.sqrt(ll - rs * rs)
        k = rc / c
        kp = -(ll - r * r) * rs / c**3  # k' = -r (l^2 - r^2) sin / c^3
        xb1 = -rs * (1.0 + k)  # xB'
        xb2 = -rc * (1.0 + k) - rs * kp  # xB''
        x21 = -rs * (1.0 + 0.5 * k)  # x2'
        x22 = -rc * (1.0 + 0.5 * k) - 0.5 * rs * kp  # x2''
        y21 = 0.5 * rc  # y2'
        y22 = -0.5 * rs  # y2''
        mass = self.jm + 0.5 * m1 * r * r + m2 * (x21 * x21 + y21 * y21 + ll * k * k / 12.0)
        mass = mass + m3 * xb1 * xb1
        half_slope = m2 * (x21 * x22 + y21 * y22 + ll * k * kp / 12.0) + m3 * xb1 * xb2
        return (
            mass * self.alpha
            + half_slope * self.w2
            + self.bm * self.w
            + 0.5 * m2 * self.g * rc
            - self.kt_iq
            - self.f_e * xb1
            + self.f_b * np.abs(xb1) * self.sgn
        )

    def sse_batch(self, x):
        """SSE of each row of x; +inf where the values are not a mechanism (r <= 0, l <= r,
        a negative mass), as sc."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        out = np.full(len(x), np.inf)
        ok = (x[:, 3] > 0) & (x[:, 4] > x[:, 3]) & (x[:, :3] >= 0).all(axis=1)
        idx = np.flatnonzero(ok)
        # Rows in chunks of CHUNK: the temporaries (CHUNK x n) stay in cache (2x faster than
        # a 200 x 2001 batch at once).
        for i in range(0, len(idx), CHUNK):
            rows = idx[i : i + CHUNK]
            e = self.residuals(x[rows])
            out[rows] = np.einsum("ij,ij->i", e, e)
        return out

    def sse(self, x):
        """SSE of one parameter vector (the scalar fitness SciPy calls)."""
        return float(self.sse_batch(x)[0])


class Counted:
    """A function that counts its calls."""

    def __init__(self, f):
        self.f, self.calls = f, 0

    def __call__(self, x):
        self.calls += 1
        return self.f(x)


def worst_error(x):
    x = np.asarray(x, dtype=float)
    return float(np.max(np.abs(x - TRUTH) / TRUTH))


def vector(estimate):
    return np.array([estimate[n] for n in NAMES])


# --- sc ---------------------------------------------------------------------------------------------


def sc_sse_at(x):
    """sc's SSE at x, read from a report: fix m1..l at x (params), free only c_d in [0, 1e-300]
    (a torque of 1e-300 * omega changes nothing), so the report's rms.equation is sc's RMS
    equation error at x: SSE = rms^2 * n."""
    p = sc.paper_params()
    p["mechanism"].update(dict(zip(NAMES, map(float, x))))
    fit = sc.identify(
        str(TRACE),
        params=p,
        method="rga-paper",
        free=["c_d"],
        bounds={"c_d": (0.0, 1e-300)},
        pop=2,
        gens=1,
        slider=False,
    )
    n = sum(i["samples"] for i in fit["inputs"])
    return fit["rms"]["equation"] ** 2 * n


def find_sc(given):
    if given:
        return Path(given)
    exe = REPO / "target" / "release" / "sc"
    if not exe.is_file():
        fail("no release sc binary at target/release/sc: run `cargo build --release -p sc-cli`")
    return exe


def run_cli(exe, args, env=None):
    """`sc identify ARGS --out FILE`: (wall time incl. process start, report)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fit.json"
        cmd = [str(exe), "identify", *args, "--no-progress", "--out", str(out)]
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            fail(f"`{' '.join(cmd)}` failed:\n{proc.stderr}", code=1)
        return wall, json.loads(out.read_text())


def best_of(repeat, run):
    """Run `run()` -> (wall, result) `repeat` times; the fastest run, and every wall time."""
    runs = [run() for _ in range(repeat)]
    walls = [r[0] for r in runs]
    return min(runs, key=lambda r: r[0]), walls


# --- the peers --------------------------------------------------------------------------------------


def scipy_de(ee, seed, **options):
    f = Counted(ee.sse)
    start = time.perf_counter()
    res = differential_evolution(f, BOUNDS, rng=seed, **options)
    wall = time.perf_counter() - start
    return wall, dict(x=res.x, nfev=int(res.nfev), calls=f.calls, nit=int(res.nit), fun=res.fun)


def numpy_rga(ee, seed, pop=200, gens=100, pc=1.0, pm=0.08, d=1.0):
    """The paper's RGA (Sec. 3.1, steps 5-9) in NumPy, vectorised over the population."""
    rng = np.random.default_rng(seed)
    span = HI - LO

    def fitness(x):
        with np.errstate(divide="ignore"):
            f = d / ee.sse_batch(x)
        return np.where(np.isfinite(f) & (f > 0), f, 0.0)

    start = time.perf_counter()
    p = LO + rng.random((pop, 5)) * span
    f = fitness(p)
    evaluations = pop
    for _ in range(gens):
        # step 5: roulette wheel on D/SSE (Eq. 39)
        cum = np.cumsum(f)
        pool = np.searchsorted(cum, rng.random(pop) * cum[-1], side="right").clip(max=pop - 1)
        p1, p2 = p[pool[0::2]], p[pool[1::2]]
        # step 6: arithmetic crossover of pool pairs with probability p_c, one alpha per gene
        cross = (rng.random(pop // 2) < pc)[:, None]
        a = rng.random((pop // 2, 5))
        c1 = np.where(cross, (1 - a) * p1 + a * p2, p1)
        c2 = np.where(cross, a * p1 + (1 - a) * p2, p2)
        child = np.empty_like(p)
        child[0::2], child[1::2] = c1, c2
        # step 7: uniform mutation of each gene with probability p_m
        mutate = rng.random((pop, 5)) < pm
        child = np.where(mutate, LO + rng.random((pop, 5)) * span, child)
        # steps 8-9: evaluate, keep the best of parents and offspring
        fc = fitness(child)
        evaluations += pop
        every_p, every_f = np.vstack([p, child]), np.concatenate([f, fc])
        keep = np.argsort(-every_f, kind="stable")[:pop]
        p, f = every_p[keep], every_f[keep]
    wall = time.perf_counter() - start
    return wall, dict(x=p[0], evaluations=evaluations, fun=d / f[0] if f[0] > 0 else np.inf)


# --- output -------------------------------------------------------------------------------------


def machine():
    cpu = platform.processor() or "?"
    try:
        for line in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines():
            if line.startswith("Model name:"):
                cpu = line.split(":", 1)[1].strip()
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} logical CPUs; Python {platform.python_version()}, "
        f"numpy {np.__version__}, scipy {scipy.__version__}, slidercrank {sc.__version__}; "
        f"RAYON_NUM_THREADS={os.environ.get('RAYON_NUM_THREADS', '(unset: all cores)')}"
    )


def fmt_time(s):
    return f"{s:.3f}" if s >= 0.1 else f"{s * 1e3:.1f} ms" if s < 1e-3 else f"{s:.4f}"


def table(rows):
    head = ["method", "wall s", "inside s", "worst rel. error", "evaluations", "SSE"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        inside = f"{r['inside']:.4f}" if r.get("inside") is not None else "-"
        lines.append(
            f"| {r['name']} | {r['wall']:.4f} | {inside} | {r['err']:.1e} | "
            f"{r['evals']} | {r['sse']:.2e} |"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sc", help="the sc binary (default: target/release/sc)")
    ap.add_argument("--seed", type=int, default=0, help="seed of every method (default 0)")
    ap.add_argument("--repeat", type=int, default=2, help="runs per sc/NumPy timing; the fastest")
    ap.add_argument("--no-scaling", action="store_true", help="skip the thread/sample scaling")
    ap.add_argument("--json", help="also write every figure to this JSON file")
    args = ap.parse_args()
    exe = find_sc(args.sc)
    seed = args.seed
    out = {"machine": machine(), "seed": seed, "repeat": args.repeat}
    print(f"machine: {out['machine']}")
    print(f"trace: {TRACE.relative_to(REPO)}; sc binary: {exe}")

    ee = EquationError(TRACE, sc.paper_params())
    print(f"samples: {ee.n}")

    # --- check the NumPy SSE against sc ---
    ours_truth, sc_truth = ee.sse(TRUTH), sc_sse_at(TRUTH)
    ours_pert, sc_pert = ee.sse(PERTURBED), sc_sse_at(PERTURBED)
    rel = abs(ours_pert - sc_pert) / sc_pert
    print("\ncheck of the NumPy equation error against sc:")
    print(f"  at the truth:     NumPy SSE {ours_truth:.3e}, sc SSE {sc_truth:.3e} (N^2 m^2)")
    print(f"  at a perturbed point: NumPy SSE {ours_pert:.15e}, sc {sc_pert:.15e}, rel. diff {rel:.1e}")
    out["check"] = dict(
        numpy_truth=ours_truth, sc_truth=sc_truth, numpy_perturbed=ours_pert,
        sc_perturbed=sc_pert, relative_difference=rel,
    )
    if not (ours_truth < 1e-20 * ours_pert and sc_truth < 1e-20 * sc_pert and rel < 1e-9):
        fail("the NumPy SSE does not match sc's: not timing anything", code=1)

    rows = []

    # --- (a) SciPy differential evolution ---
    print("\n(a) scipy.optimize.differential_evolution (strategy best1bin, popsize 15, "
          "maxiter 1000, tol 0.01, polish=True: the defaults) ...", flush=True)
    wall, de = scipy_de(ee, seed)
    de_default = dict(name="SciPy DE (defaults, polish=True)", wall=wall, inside=None,
                      err=worst_error(de["x"]), evals=de["nfev"], sse=de["fun"])
    rows.append(de_default)
    de_reach = de_default if de_default["err"] <= TARGET else None
    tightened = []
    if de_reach is None:
        for tol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-8, 1e-10, 1e-12):
            print(f"    default misses {TARGET:g} (worst {de_default['err']:.1e}); tol={tol:g} ...",
                  flush=True)
            wall, de = scipy_de(ee, seed, tol=tol)
            row = dict(name=f"SciPy DE (tol={tol:g}, polish=True)", wall=wall, inside=None,
                       err=worst_error(de["x"]), evals=de["nfev"], sse=de["fun"])
            tightened.append(row)
            if row["err"] <= TARGET:
                de_reach = row
                rows.append(row)
                break
        else:
            rows.append(tightened[-1])

    # --- (b) NumPy RGA ---
    print("(b) NumPy RGA, paper's settings (200 x 100) ...", flush=True)
    (wall, ga), ga_walls = best_of(args.repeat, lambda: numpy_rga(ee, seed))
    rows.append(dict(name="NumPy RGA (paper: 200 x 100)", wall=wall, inside=None,
                     err=worst_error(ga["x"]), evals=ga["evaluations"], sse=ga["fun"], walls=ga_walls))
    numpy_ga = rows[-1]

    # --- (c) sc CLI, (d) the wheel ---
    print("(c) sc CLI, (d) the wheel ...", flush=True)
    sc_rows = {}
    for method in ("rga", "rga-paper"):
        for slider in (False, True):
            tag = "" if not slider else " [+ slider data x_b, v_b: default]"
            cli_args = ["--method", method, str(TRACE.relative_to(REPO)), "--seed", str(seed)]
            if not slider:
                cli_args.append("--no-slider")
            (wall, rep), walls = best_of(args.repeat, lambda: run_cli(exe, cli_args))
            row = dict(name=f"sc CLI `--method {method}`{tag}", wall=wall, inside=rep["elapsed_s"],
                       err=worst_error(vector(rep["estimate"])), evals=rep["evaluations"],
                       sse=rep["rms"]["equation"] ** 2 * ee.n, walls=walls)
            sc_rows[("cli", method, slider)] = row

            def wheel():
                start = time.perf_counter()
                fit = sc.identify(str(TRACE), method=method, seed=seed, slider=slider)
                return time.perf_counter() - start, fit

            (wall, fit), walls = best_of(args.repeat, wheel)
            row = dict(name=f"wheel `identify(method=\"{method}\")`{tag}", wall=wall,
                       inside=fit["elapsed_s"], err=worst_error(vector(fit["estimate"])),
                       evals=fit["evaluations"], sse=fit["rms"]["equation"] ** 2 * ee.n,
                       walls=walls)
            sc_rows[("wheel", method, slider)] = row
    for slider in (False, True):
        for method in ("rga", "rga-paper"):
            for where in ("cli", "wheel"):
                rows.append(sc_rows[(where, method, slider)])

    print(f"\n## Peers (seed {seed}; wall = fastest of {args.repeat} runs for sc and NumPy RGA, "
          "1 run for SciPy; 'inside' = the elapsed_s sc reports)\n")
    print(table(rows))
    if tightened and de_reach is not de_default:
        print("\nSciPy DE with tightened tol:")
        print(table(tightened))

    rga_cli, rga_wheel = sc_rows[("cli", "rga", False)], sc_rows[("wheel", "rga", False)]
    pap_cli, pap_wheel = sc_rows[("cli", "rga-paper", False)], sc_rows[("wheel", "rga-paper", False)]
    ratios = []

    def ratio(label, num, den):
        ratios.append((label, num / den))

    ratio("SciPy DE (defaults) wall / sc CLI rga wall (incl. process start)",
          de_default["wall"], rga_cli["wall"])
    ratio("SciPy DE (defaults) wall / sc rga elapsed_s", de_default["wall"], rga_cli["inside"])
    ratio("SciPy DE (defaults) wall / wheel rga wall", de_default["wall"], rga_wheel["wall"])
    if de_reach is not None:
        ratio(f"SciPy DE reaching {TARGET:g} ({de_reach['name']}) / sc CLI rga wall",
              de_reach["wall"], rga_cli["wall"])
        ratio(f"SciPy DE reaching {TARGET:g} / sc rga elapsed_s", de_reach["wall"], rga_cli["inside"])
    ratio("NumPy RGA wall / sc CLI rga-paper wall (incl. process start)",
          numpy_ga["wall"], pap_cli["wall"])
    ratio("NumPy RGA wall / sc rga-paper elapsed_s", numpy_ga["wall"], pap_cli["inside"])
    ratio("NumPy RGA wall / wheel rga-paper wall", numpy_ga["wall"], pap_wheel["wall"])
    print("\n## Ratios (same run)\n")
    print("| ratio | value |\n|---|---|")
    for label, value in ratios:
        print(f"| {label} | {value:.1f}x |")
    print(f"\nsc rga reaches {TARGET:g}: {'yes' if rga_cli['err'] <= TARGET else 'NO'} "
          f"(worst {rga_cli['err']:.1e}); sc rga-paper: worst {pap_cli['err']:.1e}; "
          f"NumPy RGA: worst {numpy_ga['err']:.1e}")
    out.update(rows=rows, tightened=tightened, ratios=ratios)

    if not args.no_scaling:
        out["scaling"] = scaling(exe, ee, seed, args.repeat)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2, default=float))
        print(f"\nwrote {args.json}")


def scaling(exe, ee, seed, repeat):
    """sc rga-paper with 1 and 2 threads, on 2001 and 4002 samples; the NumPy fitness cost."""
    trace = str(TRACE.relative_to(REPO))
    base = ["--method", "rga-paper", "--seed", str(seed), "--no-slider"]
    res = {}
    print("\n## Scaling of sc rga-paper (200 x 100, --no-slider; elapsed_s, fastest of "
          f"{repeat})\n")
    print("| threads | samples | elapsed_s | evaluations | ns per sample-evaluation | "
          "ns per sample per core |\n|---|---|---|---|---|---|")
    for threads in (1, 2):
        for copies in (1, 2):
            env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
            args = base + [trace] * copies
            runs = [run_cli(exe, args, env)[1] for _ in range(repeat)]
            rep = min(runs, key=lambda r: r["elapsed_s"])
            n = sum(i["samples"] for i in rep["inputs"])
            per = rep["elapsed_s"] / (rep["evaluations"] * n) * 1e9
            res[(threads, n)] = rep["elapsed_s"]
            print(f"| {threads} | {n} | {rep['elapsed_s']:.4f} | {rep['evaluations']} | "
                  f"{per:.2f} | {per * threads:.2f} |")
    n1, n2 = ee.n, 2 * ee.n
    speedup = res[(1, n1)] / res[(2, n1)]
    linear = res[(1, n2)] / res[(1, n1)]
    print(f"\n1 -> 2 threads: {speedup:.2f}x at {n1} samples, "
          f"{res[(1, n2)] / res[(2, n2)]:.2f}x at {n2}; "
          f"{n1} -> {n2} samples (1 thread): {linear:.2f}x the time")

    # The NumPy fitness itself: one vector (what SciPy calls) and a batch of 200 (the NumPy RGA).
    x1 = PERTURBED[None, :]
    xb = np.repeat(x1, 200, axis=0)
    cost = {}
    for label, x, k in (("1 vector", x1, 1), ("batch of 200", xb, 200)):
        reps = 2000 if k == 1 else 20
        start = time.perf_counter()
        for _ in range(reps):
            ee.sse_batch(x)
        cost[label] = (time.perf_counter() - start) / (reps * k * ee.n) * 1e9
    print("NumPy SSE: " + ", ".join(f"{v:.1f} ns per sample ({k})" for k, v in cost.items()))
    return dict(
        elapsed={f"{t} threads, {n} samples": v for (t, n), v in res.items()},
        speedup_1_to_2_threads=speedup,
        time_ratio_4002_vs_2001=linear,
        numpy_ns_per_sample=cost,
    )


if __name__ == "__main__":
    main()
