"""The `sc` command and the wheel run the same sc-core code: their traces must be identical."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc

REPO = Path(__file__).resolve().parents[2]


def find_sc():
    """$SC_BIN, else the newest of target/release/sc and target/debug/sc."""
    if os.environ.get("SC_BIN"):
        return Path(os.environ["SC_BIN"])
    found = [REPO / "target" / d / "sc" for d in ("release", "debug")]
    found = [p for p in found if p.is_file() and os.access(p, os.X_OK)]
    return max(found, key=lambda p: p.stat().st_mtime) if found else None


@pytest.fixture(scope="module")
def sc_bin():
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    usage = subprocess.run([str(exe), "--help"], capture_output=True, text=True, timeout=60)
    if "simulate" not in usage.stdout + usage.stderr:
        pytest.skip(f"{exe} has no `simulate` subcommand yet")
    return exe


def run_cli(sc_bin, tmp_path, args):
    """`sc simulate ARGS --out FILE`, read back as {column: array}."""
    out = tmp_path / "trace.csv"
    proc = subprocess.run(
        [str(sc_bin), "simulate", *args, "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert out.is_file(), f"`sc simulate --out` wrote no file; stdout: {proc.stdout[:500]}"
    header = out.read_text().splitlines()[0].split(",")
    data = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    assert data.shape[1] == len(header)
    return {name: data[:, i] for i, name in enumerate(header)}


def assert_identical(cli, run):
    channels = [k for k in run if k != "stats"]
    assert list(cli) == channels  # same columns, same order
    for name in channels:
        # Both convert the same f64 values; the CSV uses round-trip formatting, so the
        # numbers must be bit-identical.
        np.testing.assert_array_equal(cli[name], run[name], err_msg=name)


def test_cli_and_wheel_agree_bit_for_bit(sc_bin, tmp_path, paper_run):
    cli = run_cli(sc_bin, tmp_path, [])
    assert cli["t"].shape == (2001,)
    assert_identical(cli, paper_run)


@pytest.mark.parametrize(
    "args, kwargs",
    [
        (["--method", "adaptive", "--rtol", "1e-9"], dict(method="adaptive", rtol=1e-9)),
        (
            ["--input", "step:t0=0.5,a1=0.4", "--t-end", "1", "--steps-per-sample", "3"],
            dict(input="step:t0=0.5,a1=0.4", t_end=1.0, steps_per_sample=3),
        ),
        (
            ["--fb-reading", "constant-push", "--theta0", "-1.5", "--omega0", "2", "--dt", "0.01"],
            dict(fb_reading="constant-push", theta0=-1.5, omega0=2.0, dt=0.01),
        ),
    ],
    ids=["adaptive", "step-input", "push-initial-state"],
)
def test_cli_and_wheel_agree_on_options(sc_bin, tmp_path, args, kwargs):
    assert_identical(run_cli(sc_bin, tmp_path, args), sc.simulate(**kwargs))


def test_cli_and_wheel_agree_on_a_params_file(sc_bin, tmp_path):
    params = sc.paper_params()
    params["mechanism"]["m3"] = 1.25
    params["load"]["f_e"] = -0.5
    path = tmp_path / "p.json"
    path.write_text(json.dumps(params))
    cli = run_cli(sc_bin, tmp_path, ["--params", str(path), "--t-end", "0.5"])
    assert_identical(cli, sc.simulate(params, t_end=0.5))
    assert_identical(cli, sc.simulate(path, t_end=0.5))
