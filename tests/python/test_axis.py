"""diagnose_axis: the computation of `sc diagnose --mechanism axis` from Python."""

import json
import pickle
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
    assert type(r) is sc.AxisDiagnoseReport and isinstance(r, dict)
    assert r["mechanism"] == "axis"
    assert r["verdict"] == "unexplained_residual"
    added = [rung["added"] for rung in r["ladder"] if rung["added"]]
    assert added[:3] == ["viscous_friction", "coulomb_friction", "offset_force"]
    # the viscous asymmetry takes over the offset, which the backward step drops
    assert r["ladder"][-1]["removed"] == "offset_force"
    assert r["effects"] == ["viscous_friction", "coulomb_friction", "asymmetric_friction"]
    # the force reads better as held over each sample, and held_force does so
    assert r["force_timing"]["held_pays"]
    # so the final error bars include each estimate's shift between the two readings
    last = r["ladder"][-1]
    shift = r["force_timing"]["shift"]
    assert set(shift) == set(last["estimates"])
    for k, d in shift.items():
        assert last["stderr"][k] >= abs(d), k
    for f in r["findings"]:
        for n, se in f["stderr"].items():
            assert se == last["stderr"][n], (f["effect"], n)
    assert r["derivative_sensitivity"]["alternate_cutoff_hz"] == pytest.approx(100.0 / 1.5)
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
    # The same report, the readers' notes (naming the columns read) included.
    assert any(n.startswith(str(emps / "emps_estimation.csv") + ": ") for n in r["notes"])
    for d in (cli, r):
        d.pop("elapsed_s")
    assert cli == r


def test_the_report_is_a_typed_dict_like_object(emps, tmp_path):
    r = sc.diagnose_axis(
        str(emps / "emps_estimation.csv"),
        validate=str(emps / "emps_validation_pulses.csv"),
        reference=emps / "emps_reference.json",
    )
    assert type(r) is sc.AxisDiagnoseReport and isinstance(r, sc.Result)
    props = {k for k, v in vars(sc.AxisDiagnoseReport).items() if isinstance(v, property)}
    assert set(r) <= props, set(r) - props
    for key in r:
        assert getattr(r, key) is r[key], key
    assert set(sc.AxisDiagnoseReport.__required_keys__) <= set(r)
    assert set(r) - set(sc.AxisDiagnoseReport.__required_keys__) <= set(
        sc.AxisDiagnoseReport.__optional_keys__
    )
    assert r.known_force is None and r.force_timing["held_pays"] is True
    assert r.verdict == "unexplained_residual"
    assert r.effects == ["viscous_friction", "coulomb_friction", "asymmetric_friction"]
    assert r.reference["parameters"]["m"]["published"] > 0
    # parameters: the final axis model, a plain dict that goes back in as a reference.
    assert r.parameters is r["parameters"] and r.parameters["kind"] == "axis"
    again = sc.diagnose_axis(
        str(emps / "emps_estimation.csv"), reference=r.parameters, effects=["viscous_friction"]
    )
    compared = again.reference["parameters"]
    assert compared["m"]["published"] == r.parameters["mechanism"]["m"]
    assert abs(compared["m"]["difference_percent"]) < 0.1  # the same data: the same mass
    # JSON and pickle round trips give an equal report of the same class.
    assert sc.AxisDiagnoseReport.from_json(r.to_json()) == r
    f = tmp_path / "axis.json"
    f.write_text(r.to_json(indent=2))
    assert sc.AxisDiagnoseReport.from_json(f) == r
    back = pickle.loads(pickle.dumps(r))
    assert type(back) is sc.AxisDiagnoseReport and back == r
    assert r.to_dict() == r and type(r.to_dict()) is dict
    assert repr(r).startswith(
        "AxisDiagnoseReport(verdict='unexplained_residual', effects=['viscous_friction', "
    )
    # Jupyter: the page, with the four figures of the CLI's (the run's curves are kept).
    page = r._repr_html_()
    assert page == sc.report_html(r) and page.startswith("<!DOCTYPE html>")
    assert page.count('<figure id="fig-') == 4 and "carries no curves" not in page
    for stem in ("axis_ladder", "axis_force", "axis_velocity", "axis_residual_velocity"):
        assert f'id="fig-{stem}"' in page, stem
    # Read back from JSON there are no curves: the figures the JSON allows, and a note.
    alone = sc.report_html(sc.AxisDiagnoseReport.from_json(r.to_json()))
    assert alone.count('<figure id="fig-') == 2 and "carries no curves" in alone
    with pytest.raises(ValueError, match="slider_crank"):
        sc.Params(r)  # an axis model is no slider-crank Params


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
    assert type(r) is sc.AxisDiagnoseReport
    assert r["effects"][:2] == ["viscous_friction", "coulomb_friction"]
    assert r.known_force["column"] == "extra" and r.known_force is r["known_force"]
    assert r.force_timing is None  # not compared with a known force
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
    with pytest.raises(ValueError, match="max_effects"):
        sc.diagnose_axis("x.csv", max_effects=-1)
    with pytest.raises(ValueError, match="slider_crank"):
        sc.diagnose_axis("x.csv", reference=sc.paper_params())
