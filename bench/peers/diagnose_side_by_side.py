#!/usr/bin/env python3
"""`sc diagnose` and the sparse-regression peer side by side on an exported sweep, scored the
way the outside evaluator scores (score_diagnose.py, the project's copy).

    SC_SWEEP_SEEDS=1 SC_SWEEP_EXPORT=/tmp/sweep \\
        cargo test --release --test diagnose_sweep -- --ignored --nocapture
    python bench/peers/diagnose_side_by_side.py /tmp/sweep [--skip-peer] [--per-effect]

DIR (the export of tests/diagnose_sweep.rs) holds manifest.json, params/<case>.json (each case's
known parameters, what a user passes as --params; the manifest case's "params"), traces/<case>.csv
and sc/<case>.json. This script runs the peer (sparse_peer.py, with this Python) over
DIR/traces into DIR/peer/, each trace with its case's params file (a case without one: DIR/
params.json; one peer process per distinct params file), (--skip-peer: reuse what is there),
scores DIR/sc and DIR/peer with
the scorer (its summary lines are printed, and DIR/scores_<tool>.json written), and prints one
Markdown table: the scorer's figures (precision, recall, null false-positive rate, verdict
accuracy, median parameter error and the share within 15 %, out-of-catalogue -> unexplained),
recall per sample period (1 ms and 20 ms, from the manifest's difficulty "<strength>/<input>/
<dt>") and per category, and the median and maximum wall time per case (each report's
elapsed_s: the diagnosis alone, without process start). It adds the standard-error coverage:
over single-effect cases whose hidden effect is named first-hand, the share whose main parameter
(the scorer's MAIN_KEY; |a| and |mu_e| compared) lies within 2 and within 3 of the report's
findings[i].stderr[key] (a missing or non-finite stderr counts as not covered). --per-effect adds
a table of recall per hidden effect (single and combo cases).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import score_diagnose as scorer  # noqa: E402

TOOLS = ("sc", "peer")


def median(xs):
    xs = sorted(xs)
    if not xs:
        return math.nan
    n = len(xs)
    return xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])


def params_of(d, case):
    """The known-parameters file of a case: its manifest "params" (relative to DIR), else
    DIR/params.json."""
    rel = case.get("params")
    return os.path.join(d, rel) if rel else os.path.join(d, "params.json")


def run_peer(d, cases):
    """The peer over every case's trace, one process per distinct params file."""
    groups = {}
    for c in sorted(cases, key=lambda c: c["id"]):
        groups.setdefault(params_of(d, c), []).append(os.path.join(d, "traces", f"{c['id']}.csv"))
    start = time.perf_counter()
    for params, traces in groups.items():
        cmd = [sys.executable, os.path.join(HERE, "sparse_peer.py"), "--params", params,
               "--out", os.path.join(d, "peer")] + traces
        subprocess.run(cmd, check=True)
    return time.perf_counter() - start, sum(len(t) for t in groups.values()), len(groups)


def stderr_coverage(d, tool, cases):
    """(within 2 stderr, within 3 stderr, n, n with a finite stderr) over single cases named
    first-hand."""
    w2 = w3 = n = n_se = 0
    for c in cases:
        if c.get("category") != "single" or len(c["hidden_effects"]) != 1:
            continue
        h = c["hidden_effects"][0]
        key = scorer.MAIN_KEY.get(h["effect"])
        rep, _ = scorer.load_report(os.path.join(d, tool, f"{c['id']}.json"))
        if rep is None or key is None:
            continue
        f = next((f for f in rep.get("findings") or []
                  if isinstance(f, dict) and f.get("effect") == h["effect"]), None)
        if f is None or key not in (f.get("parameters") or {}):
            continue
        n += 1
        est, truth = float(f["parameters"][key]), float(h["parameters"][key])
        if key in scorer.ABS_COMPARE:
            est, truth = abs(est), abs(truth)
        se = (f.get("stderr") or {}).get(key)
        if not isinstance(se, (int, float)) or not math.isfinite(se):
            continue
        n_se += 1
        w2 += abs(est - truth) <= 2.0 * se
        w3 += abs(est - truth) <= 3.0 * se
    return w2, w3, n, n_se


def score(d, tool, cases):
    reports = os.path.join(d, tool)
    print(f"{tool}: ", end="", flush=True)
    scorer.main(["--manifest", os.path.join(d, "manifest.json"), "--reports", reports,
                 "--json", os.path.join(d, f"scores_{tool}.json"), "--quiet"])
    rows = [scorer.score_case(c, *scorer.load_report(os.path.join(reports, f"{c['id']}.json")))
            for c in cases]
    times = []
    for c in cases:
        rep, _ = scorer.load_report(os.path.join(reports, f"{c['id']}.json"))
        t = rep.get("elapsed_s") if rep else None
        if isinstance(t, (int, float)) and math.isfinite(t):
            times.append(float(t))
    return rows, scorer.summarise(rows), times


def recall(rows, keep):
    rr = [r for r in rows if keep(r)]
    h = sum(len(r["hidden"]) for r in rr)
    m = sum(len(r["matched"]) for r in rr)
    return m, h


def frac(a, b):
    return "-" if b == 0 else f"{a}/{b} ({100.0 * a / b:.0f} %)"


def pct(x):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100.0 * x:.1f} %"


def dt_of(r):
    return r["difficulty"].rsplit("/", 1)[-1]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", help="the export directory (SC_SWEEP_EXPORT)")
    ap.add_argument("--skip-peer", action="store_true", help="reuse DIR/peer instead of running the peer")
    ap.add_argument("--per-effect", action="store_true", help="also a table of recall per hidden effect")
    a = ap.parse_args(argv)
    d = a.dir
    with open(os.path.join(d, "manifest.json")) as f:
        man = json.load(f)
    cases = man["cases"] if isinstance(man, dict) else man
    if not a.skip_peer:
        wall, n, procs = run_peer(d, cases)
        print(f"peer: {n} traces in {wall:.1f} s ({procs} Python processes, one per params file)")
    res = {t: score(d, t, cases) for t in TOOLS}
    cover = {t: stderr_coverage(d, t, cases) for t in TOOLS}

    lines = [("cases", lambda rows, s, ts: f"{s['n_cases']} (missing reports: {s['n_missing']})")]
    lines += [
        ("precision (correct findings / findings)",
         lambda rows, s, ts: f"{pct(s['precision'])} ({s['n_correct_findings']}/{s['n_findings']})"),
        ("recall (hidden effects named / hidden)",
         lambda rows, s, ts: f"{pct(s['recall'])} ({s['n_hidden_named']}/{s['n_hidden']})"),
    ]
    for dt in ("1ms", "20ms"):
        lines.append((f"recall at {dt[:-2]} ms", lambda rows, s, ts, dt=dt: frac(*recall(rows, lambda r: dt_of(r) == dt))))
    for cat in ("single", "combo"):
        lines.append((f"recall, {cat} cases", lambda rows, s, ts, cat=cat: frac(*recall(rows, lambda r: r["category"] == cat))))
    lines += [
        ("null false-positive rate", lambda rows, s, ts: f"{pct(s['null_fp'])} (of {s['n_null']})"),
        ("out-of-catalogue -> unexplained_residual",
         lambda rows, s, ts: frac(sum(r["verdict_ok"] for r in rows if r["category"] == "ooc"),
                                  sum(1 for r in rows if r["category"] == "ooc"))),
        ("verdict accuracy", lambda rows, s, ts: pct(s["verdict_acc"])),
        ("median parameter error (single, named first-hand)",
         lambda rows, s, ts: f"{pct(s['param_err_median'])} (n = {s['n_param']})"),
        ("parameters within 15 %", lambda rows, s, ts: pct(s["param_within_15pct"])),
        ("main parameter within 2 stderr (single, named first-hand)", "cover2"),
        ("main parameter within 3 stderr (single, named first-hand)", "cover3"),
        ("median wall time per case", lambda rows, s, ts: f"{median(ts):.3f} s"),
        ("max wall time per case", lambda rows, s, ts: f"{max(ts):.3f} s" if ts else "-"),
    ]
    print()
    print("| figure | sc diagnose | sparse peer |")
    print("|---|---|---|")
    for label, f in lines:
        if f in ("cover2", "cover3"):
            i = 0 if f == "cover2" else 1
            cells = [frac(cover[t][i], cover[t][2]) + f" ({cover[t][3]} with a stderr)"
                     for t in TOOLS]
        else:
            cells = [f(*res[t]) for t in TOOLS]
        print(f"| {label} | " + " | ".join(cells) + " |")

    if a.per_effect:
        effects = []
        for c in cases:
            for h in c["expected"]["effects"]:
                if h not in effects:
                    effects.append(h)
        print()
        print("| hidden effect | sc: single | sc: combo | peer: single | peer: combo |")
        print("|---|---|---|---|---|")
        for e in sorted(effects, key=lambda x: list(scorer.MAIN_KEY).index(x) if x in scorer.MAIN_KEY else 99):
            cells = []
            for t in TOOLS:
                rows = res[t][0]
                for cat in ("single", "combo"):
                    rr = [r for r in rows if r["category"] == cat and e in r["hidden"]]
                    cells.append(frac(sum(e in r["matched"] for r in rr), len(rr)))
            print(f"| {e} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
