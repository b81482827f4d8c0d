"""slidercrank.diagnose: the same computation and report as `sc diagnose`."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc
from test_cli import find_sc

REPO = Path(__file__).resolve().parents[2]
STORY = "data/paper_story.csv"  # relative to REPO: the CLI and the wheel get the same string


@pytest.fixture(autouse=True)
def in_repo(monkeypatch):
    monkeypatch.chdir(REPO)


@pytest.fixture(scope="module")
def story():
    return sc.diagnose(STORY)


def test_paper_story_names_the_damping(story):
    assert story["verdict"] == "effects_found"
    f = story["findings"][0]
    assert f["effect"] == "crank_viscous_damping"
    assert abs(f["parameters"]["c_d"] - 3.145e-4) < 0.05 * 3.145e-4
    assert f["stderr"]["c_d"] > 0
    assert f["gain"]["omega_rms_after"] < 0.2 * f["gain"]["omega_rms_before"]
    assert story["extended"]["parameters"]["effects"]["crank_viscous_damping"]["c_d"] > 0
    assert "crank_viscous_damping" in story["summary"]
    # Nothing structured is left, so nothing is demoted to a partial explanation.
    assert story.partial_findings == [] and story["partial_findings"] == []
    assert f["gain"]["delta_bic_output_structured"] is None


def test_same_report_as_the_cli(story, tmp_path):
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    out = tmp_path / "r.json"
    run = subprocess.run(
        [str(exe), "diagnose", STORY, "--out", str(out)], capture_output=True, text=True, timeout=600
    )
    assert run.returncode == 0, run.stderr
    cli = json.loads(out.read_text())
    for key in cli:
        if key != "elapsed_s":
            assert cli[key] == story[key], key


def test_the_encoder_zero_is_the_extended_models(story):
    z = story.encoder_zero
    assert set(z) == {"theta_offset_rad", "stderr_rad"}
    assert z["theta_offset_rad"] == story["extended"]["parameters"].get("theta_offset", 0.0)
    assert z["stderr_rad"] > 0
    assert sc.diagnose(STORY, refine=False).encoder_zero is None


def test_extended_parameters_simulate(story):
    run = sc.simulate(story["extended"]["parameters"], t_end=0.1)
    assert np.all(np.isfinite(run["theta"]))


def test_arrays_in_and_a_validation_trace():
    g = sc.simulate(input="square:amp=0.5,period=1")
    trace = {"t": g["t"], "theta": g["theta"], "omega": g["omega"], "iq": g["iq"]}
    r = sc.diagnose(trace, validate=[trace], effects=["torque_ripple"], refine=False)
    assert [d["role"] for d in r["data"]] == ["estimation", "holdout"]
    assert {c["effect"] for c in r["candidates"]} == {"torque_ripple"}
    assert r["verdict"] == "no_significant_effect", r["summary"]


def test_bad_arguments_raise():
    with pytest.raises(ValueError, match="unknown effect `gremlins`"):
        sc.diagnose(STORY, effects="gremlins")
    with pytest.raises(ValueError, match="holdout"):
        sc.diagnose(STORY, holdout=1.5)
    with pytest.raises(ValueError, match="m9"):
        sc.diagnose(STORY, free=["m9"])
    with pytest.raises(TypeError, match="effects"):
        sc.diagnose(STORY, effects=[1, 2])
    with pytest.raises(FileNotFoundError, match="no/such.csv"):
        sc.diagnose("no/such.csv")
    with pytest.raises(ValueError, match="max_effects"):
        sc.diagnose(STORY, max_effects=0)
    with pytest.raises(ValueError, match="max_effects"):
        sc.diagnose(STORY, max_effects=-1)


def test_a_continuous_current_read_as_linear(tmp_path):
    """A current logged as samples of a continuous chirp (sc.simulate without hold=True):
    read as held, the diagnosis sees the half-sample delay as a model error; read as linear
    (intersample="foh") it names nothing, and "auto" keeps that reading. The CLI's
    --intersample foh gives the same report."""
    run = sc.simulate(input="chirp:amp=0.6,f0=0.2,f1=3", t_end=2.0, noise_theta=1e-4,
                      noise_omega=1e-3, drop=["alpha"], seed=1)
    linear = sc.diagnose(run, intersample="foh")
    assert linear.verdict == "no_significant_effect", linear.summary
    assert {d["intersample"] for d in linear["data"]} == {"foh"}
    held = sc.diagnose(run)
    assert {d["intersample"] for d in held["data"]} == {"zoh"}
    assert held.verdict != "no_significant_effect", held.summary
    auto = sc.diagnose(run, intersample="auto")
    assert {d["intersample"] for d in auto["data"]} == {"foh"}
    assert any(n.startswith("intersample auto: foh kept") for n in auto["notes"]), auto["notes"]
    with pytest.raises(ValueError, match="intersample"):
        sc.diagnose(run, intersample="linear")
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    path = tmp_path / "chirp.csv"
    run.to_csv(path)
    again = sc.diagnose(str(path), intersample="foh")
    cli = subprocess.run([str(exe), "diagnose", str(path), "--intersample", "foh"],
                         capture_output=True, text=True, timeout=600)
    assert cli.returncode == 0, cli.stderr
    report = json.loads(cli.stdout)
    for key in report:
        if key != "elapsed_s":
            assert report[key] == again[key], key
