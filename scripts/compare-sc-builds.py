#!/usr/bin/env python3
"""Run the same sc commands with two builds of sc and require the same answers.

    python3 scripts/compare-sc-builds.py BUILD_A BUILD_B

scripts/test-all.sh uses it to check that the statically linked release binary that
scripts/build-sc.sh makes answers as the dynamically linked test build does: the same CSV bytes
from `sc simulate`, the same JSON from `sc identify` and `sc diagnose` (slider-crank and axis)
once the wall times (`elapsed_s`) are dropped. Floating-point results are compared exactly.
Exits 1 naming the first command and field that differ. Standard library only.
"""
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
COMMANDS = [
    ["simulate", "--params", "data/paper_params.json", "--input", "chirp:amp=0.6,f0=0.2,f1=3",
     "--t-end", "2", "--dt", "0.001"],
    ["identify", "--no-progress", "data/paper_sec52.csv"],
    ["identify", "--no-progress", "--no-slider", "data/paper_sec52.csv"],
    ["identify", "--no-progress", "--mechanism", "axis", "data/emps/emps_estimation.csv"],
    ["diagnose", "data/paper_story.csv"],
    ["diagnose", "--mechanism", "axis", "data/emps/emps_estimation.csv"],
]


def without_times(value):
    """The JSON value with every key named `elapsed_s` removed, at any depth."""
    if isinstance(value, dict):
        return {k: without_times(v) for k, v in value.items() if k != "elapsed_s"}
    if isinstance(value, list):
        return [without_times(v) for v in value]
    return value


def first_difference(a, b, path="$"):
    """The JSON path of the first place where a and b differ, or None."""
    if type(a) is not type(b):
        return path
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                return f"{path}.{k}"
            d = first_difference(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path} (length {len(a)} against {len(b)})"
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} against {b!r}"


def run(sc, args):
    done = subprocess.run([sc, *args], cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{sc} {' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    return done.stdout


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    a, b = sys.argv[1:]
    for args in COMMANDS:
        out_a, out_b = run(a, args), run(b, args)
        shown = "sc " + " ".join(args)
        if args[0] == "simulate":
            same = out_a == out_b
            where = None if same else "the CSV text"
        else:
            where = first_difference(without_times(json.loads(out_a)), without_times(json.loads(out_b)))
            same = where is None
        if not same:
            sys.exit(f"{shown}: the builds differ at {where}\n  {a}\n  {b}")
        print(f"same answers: {shown}")


if __name__ == "__main__":
    main()
