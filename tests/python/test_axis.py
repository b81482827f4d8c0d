"""diagnose_axis: the computation of `sc diagnose --mechanism axis` from Python."""

import json
import subprocess

import numpy as np
import pytest

import slidercrank as sc
from test_cli import find_sc


@pytest.fixture(scope="module")
def emps(repo):
    return repo / "data" / "emps"


def test_emps_report_matches_the_cli(emps, tmp_path):
    args = dict(
        validate=str(emps / "emps_validation_pulses.csv"),
        reference=emps / "emps_reference.json",
    )
    r = sc.diagnose_axis(str(emps / "emps_estimation.csv"), **args)
    assert r["mechanism"] == "axis"
    assert r["verdict"] == "unexplained_residual"
    added = [rung["added"] for rung in r["ladder"] if rung["added"]]
    assert added[:3] == ["viscous_friction", "coulomb_friction", "offset_force"]
    # the viscous asymmetry takes over the offset, which the backward step drops
    assert r["ladder"][-1]["removed"] == "offset_force"
    assert r["effects"] == ["viscous_friction", "coulomb_friction", "asymmetric_friction"]
    # the force reads better as held over each sample, and held_force does so
    assert r["force_timing"]["held_pays"]
    h = sc.diagnose_axis(str(emps / "emps_estimation.csv"), held_force=True, **args)
    assert h["data"]["preprocessing"]["force_alignment"].startswith("held")
    assert "force_timing" not in h
    assert h["residual"]["heldout_rms_force"] < 0.7 * r["residual"]["heldout_rms_force"]
    for k in ("m", "f_v", "f_c", "f_0"):
        assert abs(r["reference"]["parameters"][k]["difference_percent"]) < 2.0
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    out = tmp_path / "cli.json"
    subprocess.run(
        [str(exe), "diagnose", "--mechanism", "axis", str(emps / "emps_estimation.csv"),
         "--validate", args["validate"], "--reference", str(args["reference"]),
         "--out", str(out)],
        check=True, capture_output=True,
    )
    cli = json.loads(out.read_text())
    for d in (cli, r):
        d.pop("elapsed_s")
        d.pop("notes")  # the CLI's notes name the columns it read
    assert cli == r


def test_dict_records_and_known_force():
    # An axis simulated with friction, as a dict of arrays with an extra column.
    t = np.arange(0, 6.0, 1e-3)
    m, fv, fc = 20.0, 60.0, 12.0
    u = 150 * np.sin(2 * np.pi * 0.4 * t) + 60 * np.sin(2 * np.pi * 1.3 * t)
    q = np.zeros_like(t)
    v = 0.0
    for k in range(1, len(t)):
        a = (u[k - 1] - fv * v - fc * np.sign(v)) / m
        v += 1e-3 * a
        q[k] = q[k - 1] + 1e-3 * v
    rec = {"t": t, "q": q, "force": u, "extra": np.zeros_like(t)}
    r = sc.diagnose_axis(rec, known_force="extra")
    assert r["effects"][:2] == ["viscous_friction", "coulomb_friction"]
    assert r["known_force"]["column"] == "extra"
    assert abs(r["parameters"]["mechanism"]["m"] - m) < 0.05 * m


def test_bad_input_raises():
    with pytest.raises(ValueError, match="missing q"):
        sc.diagnose_axis({"t": [0.0, 1.0], "u": [0.0, 0.0]})
    with pytest.raises(TypeError, match="records"):
        sc.diagnose_axis(42)
    with pytest.raises(FileNotFoundError):
        sc.diagnose_axis("no/such/file.csv")
    with pytest.raises(ValueError, match="max_effects"):
        sc.diagnose_axis("x.csv", max_effects=0)
    with pytest.raises(ValueError, match="slider_crank"):
        sc.diagnose_axis("x.csv", reference=sc.paper_params())
