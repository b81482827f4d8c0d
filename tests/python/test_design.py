"""design_input from Python: the same design as `sc design-input` from the same report, the
designed input within its limits and separating the rivals better than the old menu, the
plot, and bad arguments raising ValueError/TypeError that name them."""

import json
import subprocess

import numpy as np
import pytest

import slidercrank as sc
from test_cli import find_sc
from test_closed_loop import without_wall_time


@pytest.fixture(scope="module")
def story(repo):
    """The paper story's diagnosis (damping, Coulomb torque and torque-constant error
    confounded under a constant current)."""
    return sc.diagnose(str(repo / "data" / "paper_story.csv"))


def test_the_design_separates_the_paper_story_within_its_limits(story):
    d = sc.design_input(story)
    s = d["summary"]
    assert s["origin"]["rivals"] == [
        "crank_viscous_damping",
        "motor_coulomb_friction",
        "torque_constant_error",
    ]
    assert s["chosen"] == "designed"
    assert d["t"].dtype == np.float64 and d["iq"].shape == d["t"].shape
    assert np.all(np.abs(d["iq"]) <= s["limits"]["max_current_a"] + 1e-12)
    assert s["designed"]["peak_speed"] <= s["limits"]["max_speed_rad_s"]
    menu = max(
        m["discrimination"]["min_delta_bic"]
        for m in s["menu"]
        if m["discrimination"] is not None
    )
    assert s["designed"]["min_delta_bic"] > menu
    assert set(d["predictions"]) == set(s["origin"]["rivals"])
    for p in d["predictions"].values():
        assert p["theta"].shape == d["t"].shape
    # The spec and the table are the same input; `simulate` runs both.
    table = sc.simulate(input={"t": d["t"], "iq": d["iq"]}, t_end=float(d["t"][-1]), dt=0.02)
    spec = sc.simulate(input=s["input"], t_end=float(d["t"][-1]), dt=0.02, hold=True)
    np.testing.assert_allclose(table.theta, spec.theta, rtol=0, atol=1e-9)
    # The same seed, the same design; JSON text works as well as the report.
    again = sc.design_input(json.dumps(dict(story)))
    np.testing.assert_array_equal(again["iq"], d["iq"])


def test_the_cli_gives_the_same_design(story, repo, tmp_path):
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary")
    report = tmp_path / "report.json"
    report.write_text(json.dumps(dict(story)))
    table, summary = tmp_path / "next.csv", tmp_path / "design.json"
    run = subprocess.run(
        [str(exe), "design-input", str(report), "--out", str(table), "--summary", str(summary)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr
    ours = sc.design_input(story)
    assert without_wall_time(json.loads(summary.read_text())) == without_wall_time(
        ours["summary"]
    )
    data = np.loadtxt(table, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(data[:, 0], ours["t"])
    np.testing.assert_array_equal(data[:, 1], ours["iq"])


def test_limits_and_named_rivals(story):
    d = sc.design_input(
        story,
        rivals="crank_viscous_damping,slider_viscous_friction",
        max_current=0.3,
        max_speed=12.0,
        duration=2.0,
    )
    s = d["summary"]
    assert np.all(np.abs(d["iq"]) <= 0.3 + 1e-12)
    assert s["designed"]["peak_speed"] <= 12.0
    assert len(d["t"]) == 101
    assert list(d["predictions"]) == ["crank_viscous_damping"]
    assert any("slider_viscous_friction" in n for n in s["notes"])


def test_the_plot_draws_the_input_and_the_differences(story):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from slidercrank import plot

    d = sc.design_input(story)
    fig = plot.design(d)
    assert len(fig.axes) == 3
    assert len(fig.axes[2].lines) == len(d["predictions"]) - 1
    with pytest.raises(ValueError, match="predictions"):
        plot.design({"t": [], "iq": [], "summary": {}})


@pytest.mark.parametrize(
    "kwargs, error, pattern",
    [
        ({"rivals": "crank_viscous_damping,gremlins"}, ValueError, "unknown effect"),
        ({"rivals": "crank_viscous_damping,torque_ripple"}, ValueError, "torque_ripple:K"),
        ({"max_current": -1.0}, ValueError, "max_current must be a positive number"),
        ({"population": 3}, ValueError, "population"),
        ({"seed": "x"}, TypeError, "seed"),
        ({"finding": 9}, ValueError, "finding 9"),
    ],
)
def test_bad_arguments_raise_naming_them(story, kwargs, error, pattern):
    with pytest.raises(error, match=pattern):
        sc.design_input(story, **kwargs)


def test_bad_reports_raise():
    with pytest.raises(TypeError, match="report must be"):
        sc.design_input(5)
    with pytest.raises(ValueError, match="not valid JSON"):
        sc.design_input("{oops")
    with pytest.raises(ValueError, match="mechanism"):
        sc.design_input({"mechanism": "pendulum"})
    with pytest.raises(ValueError, match="parameters: missing"):
        sc.design_input({"mechanism": "axis"})


def test_an_axis_report_gets_a_force_profile_within_its_limits(repo):
    emps = repo / "data" / "emps"
    report = sc.diagnose_axis(
        str(emps / "emps_estimation.csv"), validate=str(emps / "emps_validation_pulses.csv")
    )
    with pytest.raises(ValueError, match="--rivals"):
        sc.design_input(report, max_force=150.0, max_speed=0.3, stroke=0.2)
    d = sc.design_input(
        report,
        rivals="asymmetric_friction,offset_force",
        max_force=150.0,
        max_speed=0.3,
        stroke=0.2,
    )
    s = d["summary"]
    assert s["chosen"] == "designed"
    assert np.all(np.abs(d["u"]) <= 150.0 + 1e-9)
    assert s["designed"]["peak_travel"] <= 0.2 and s["designed"]["within_limits"]
    assert s["gain_over_menu"] > 0
