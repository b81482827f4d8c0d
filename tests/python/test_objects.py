"""Params, Trace, read_trace, effects: validated value objects that work wherever dicts do,
and pickle."""

import copy
import io
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc

REPO = Path(__file__).resolve().parents[2]


def test_params_validate_round_trip_and_pickle(tmp_path):
    p = sc.Params.paper()
    assert p == sc.Params(sc.paper_params())
    d = p.to_dict()
    d["effects"] = {"crank_viscous_damping": {"c_d": 3.145e-4}}
    q = sc.Params.from_dict(d)
    assert q["effects"]["crank_viscous_damping"]["c_d"] == 3.145e-4
    assert sc.Params.from_json(q.to_json()) == q
    f = tmp_path / "p.json"
    f.write_text(q.to_json(indent=2))
    assert sc.Params.from_json(f) == q
    assert pickle.loads(pickle.dumps(q)) == q
    # Immutable: edits of what it hands out do not reach it.
    q["mechanism"]["r"] = 1.0
    assert q["mechanism"]["r"] == 0.03
    # Accepted wherever a params dict is.
    run = sc.simulate(q, t_end=0.05)
    assert np.all(np.isfinite(run["theta"]))
    bad = p.to_dict()
    bad["mechanism"]["l"] = 0.01
    with pytest.raises(ValueError, match="mechanism.l"):
        sc.Params(bad)
    with pytest.raises(ValueError, match="mechanism.l"):
        sc.check_params(bad)


def test_trace_read_views_pickle_and_use(tmp_path):
    run = sc.simulate(t_end=0.5)
    tr = sc.Trace.from_dict(run)
    assert len(tr) == 501 and tr.x_b is not None
    assert np.shares_memory(tr.theta, run["theta"])  # float64 arrays are not copied
    with pytest.raises(ValueError):
        tr.theta[0] = 1.0  # read-only view
    back = pickle.loads(pickle.dumps(tr))
    assert list(back) == list(tr) and np.array_equal(back.theta, tr.theta)
    fit = sc.identify(tr, method="rls")
    assert abs(fit["estimate"]["m3"] - 0.6) < 1e-6
    f = REPO / "data" / "paper_story.csv"
    story = sc.read_trace(f)
    assert story.omega is not None and story.alpha is None
    assert len(story) == 201
    with pytest.raises(ValueError, match="samples"):
        sc.Trace(t=[0, 1, 2], theta=[0, 1], iq=[0, 0, 0])
    with pytest.raises(ValueError, match="required"):
        sc.Trace(t=[0, 1], theta=None, iq=[0, 0])
    with pytest.raises(FileNotFoundError):
        sc.read_trace(tmp_path / "missing.csv")
    bad = tmp_path / "bad.csv"
    bad.write_text("t,theta,iq\n0,0,0.4\n0.001,abc,0.4\n")
    with pytest.raises(ValueError, match="line 3"):
        sc.read_trace(bad)


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    df = sc.Trace.from_dict(sc.simulate(t_end=0.01)).to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns)[:2] == ["t", "theta"]


def test_effects_catalogue():
    cat = sc.effects()
    ids = [e["id"] for e in cat]
    assert ids[0] == "crank_viscous_damping" and len(ids) == 10
    ripple = cat[ids.index("torque_ripple")]
    assert [p["key"] for p in ripple["params"]] == ["a", "k", "psi"]


def test_simulate_effects_noise_and_hold():
    fx = {"crank_viscous_damping": {"c_d": 3.145e-4}}
    a = sc.simulate(effects=fx, t_end=0.5)
    p = sc.paper_params()
    p["effects"] = fx
    b = sc.simulate(p, t_end=0.5)
    assert np.array_equal(a["theta"], b["theta"])
    n = sc.simulate(t_end=0.1, noise=(1e-3, 0.01), seed=2)
    m = sc.simulate(t_end=0.1, noise_theta=1e-3, noise_omega=0.01, seed=2)
    assert np.array_equal(n["theta"], m["theta"]) and np.array_equal(n["omega"], m["omega"])
    with pytest.raises(ValueError, match="not both"):
        sc.simulate(noise=1e-3, noise_theta=1e-3)
    with pytest.raises(TypeError, match="noise"):
        sc.simulate(noise="loud")
    with pytest.raises(ValueError, match="gremlins"):
        sc.simulate(effects={"gremlins": {}})
    held = sc.simulate(input="sine:offset=0,amp=1,freq=1", t_end=0.1, hold=True)
    cont = sc.simulate(input="sine:offset=0,amp=1,freq=1", t_end=0.1)
    assert np.array_equal(held["iq"], cont["iq"]) and not np.array_equal(held["theta"], cont["theta"])


def test_results_are_dicts_with_to_dict_and_parameters():
    fit = sc.identify(sc.simulate(t_end=0.5), method="rls")
    assert isinstance(fit, dict) and isinstance(fit, sc.Result)
    assert isinstance(fit.parameters, sc.Params)
    assert fit.parameters["mechanism"]["m3"] == fit["parameters"]["mechanism"]["m3"]
    plain = fit.to_dict()
    assert type(plain) is dict and plain == fit
    assert pickle.loads(pickle.dumps(fit)) == fit
    r = sc.diagnose(str(REPO / "data" / "paper_story.csv"), refine=False)
    assert "crank_viscous_damping" in r.parameters["effects"]


# --- issue 14: objects that fit together ---------------------------------------------------

CHANNELS = ["t", "theta", "omega", "alpha", "iq", "x_b", "v_b"]


def test_simulate_returns_a_trace_that_works_as_the_dict_did():
    run = sc.simulate(t_end=0.5)
    assert type(run) is sc.Trace
    assert list(run) == CHANNELS + ["stats"] and list(run.keys()) == list(run)
    assert len(run.keys()) == len(run.items()) == len(run.values()) == 8
    assert run["stats"] is run.stats and run.stats["steps"] >= 500
    assert run["theta"] is run.theta and "stats" in run and "notes" not in run
    assert run.channels == CHANNELS
    plain = dict(run)
    assert list(plain) == CHANNELS + ["stats"]
    copied = run.to_dict()
    assert type(copied) is dict and list(copied) == list(plain)
    assert not np.shares_memory(copied["theta"], run.theta) and copied["stats"] == run.stats
    again = sc.Trace.from_dict(copied)
    assert again == run and again.stats == run.stats
    short = sc.simulate(t_end=0.1, drop=["alpha", "slider"])
    assert list(short) == ["t", "theta", "omega", "iq", "stats"]
    assert short.alpha is None and short.x_b is None and len(short) == 101
    back = pickle.loads(pickle.dumps(run))
    assert back == run and back.stats == run.stats
    back.theta[0] = 1.0  # an unpickled trace owns its arrays
    assert run.theta[0] == 0.0
    assert run != sc.simulate(t_end=0.5, theta0=0.1) and run != plain


def test_trace_csv_round_trip(tmp_path):
    runs = [
        sc.simulate(t_end=0.5),
        sc.simulate(t_end=0.3, noise=(1e-3, 1e-2), drop=["alpha"], seed=3),
        sc.simulate(input="chirp:amp=0.6,f0=0.2,f1=3", t_end=1.0, dt=0.002, hold=True),
    ]
    for i, run in enumerate(runs):
        path = tmp_path / f"run{i}.csv"
        assert run.to_csv(path) is None
        back = sc.read_trace(path)
        assert back == run, i
        for k in run.channels:  # bit for bit, signs of zeros included
            assert back[k].tobytes() == run[k].tobytes(), (i, k)
        assert back.stats is None and back.notes == [] and "stats" not in back
        assert run.to_csv() == path.read_text()
        buf = io.StringIO()
        run.to_csv(buf)
        assert buf.getvalue() == path.read_text()
    # The file reads as sc identify reads it: the same fit from the file and from memory.
    a = sc.identify(tmp_path / "run0.csv", method="rls")
    b = sc.identify(runs[0], method="rls")
    assert a.estimate == b.estimate and a.inputs[0]["file"].endswith("run0.csv")


def test_params_json_round_trip():
    p = sc.Params.paper()
    assert sc.Params.from_json(p.to_json()) == p
    assert sc.Params.from_json(p.to_json(indent=2)) == p
    fit = sc.identify(sc.simulate(t_end=0.5), method="rls")
    assert sc.Params.from_json(fit.parameters.to_json()) == fit.parameters
    assert sc.Params(fit) == fit.parameters  # an identify result reads as its parameters


def test_a_differentiated_fit_carries_its_replica_check_and_the_corrected_estimate():
    # A square wave read on a 4096-count encoder, omega not measured: the equation error
    # differentiates the counts, and the replica check corrects its bias.
    trace = sc.simulate(
        input="square:amp=0.5,period=1",
        t_end=2.0,
        counts_per_rev=4096,
        drop=["omega", "alpha", "slider"],
    )
    fit = sc.identify(trace)
    check = fit.replica_check
    assert check is not None and check is fit["replica_check"]
    assert check["replicas"] == 1  # an exact lattice without noise: deterministic
    for name, est in fit.estimate.items():
        assert est == pytest.approx(check["uncorrected"][name] - check["shift"][name], rel=1e-12)
        assert fit.stderr[name] >= check["spread"][name]
        assert fit.stderr[name] >= 0.5 * abs(check["shift"][name])
    assert sc.identify(sc.simulate(t_end=0.5)).replica_check is None  # omega, alpha measured


def test_identify_result_is_a_typed_dict_like_object(tmp_path, monkeypatch):
    fit = sc.identify(sc.simulate(t_end=0.5), method="rls", refine=True)
    assert type(fit) is sc.IdentifyResult and isinstance(fit, dict)
    props = {k for k, v in vars(sc.IdentifyResult).items() if isinstance(v, property)}
    assert set(fit) - {"parameters"} <= props, set(fit) - props
    for key in set(fit) - {"parameters"}:
        assert getattr(fit, key) is fit[key] or getattr(fit, key) == fit[key], key
    assert fit.refine is not None and fit.derivative_sensitivity is None
    assert fit.parameters == sc.Params(fit["parameters"])
    assert set(sc.IdentifyResult.__required_keys__) <= set(fit)
    assert pickle.loads(pickle.dumps(fit)) == fit
    assert type(pickle.loads(pickle.dumps(fit))) is sc.IdentifyResult
    text = fit.to_json()
    assert json.loads(text) == fit and text == json.dumps(fit)
    assert sc.IdentifyResult.from_json(text) == fit
    f = tmp_path / "fit.json"
    f.write_text(fit.to_json(indent=2))
    assert sc.IdentifyResult.from_json(f) == fit and sc.IdentifyResult.from_json(str(f)) == fit
    assert sc.Params.from_json(f) == fit.parameters  # the CLI's result file reads as params
    with pytest.raises(ValueError, match="not an object"):
        sc.IdentifyResult.from_json("[1, 2]")
    r = repr(fit)
    assert r.startswith("IdentifyResult(method='rls+refine', estimate={") and len(r) < 500
    assert "more keys" in r
    # Jupyter: HTML from the core's renderer when it has one, else None (plain repr).
    monkeypatch.delattr(sc._objects._slidercrank, "report_html", raising=False)
    assert fit._repr_html_() is None
    seen = []
    monkeypatch.setattr(
        sc._objects._slidercrank,
        "report_html",
        lambda rep, figures: seen.append((rep, figures)) or "<b>x</b>",
        raising=False,
    )
    assert fit._repr_html_() == "<b>x</b>" and seen == [(fit, fit._figures)]
    assert fit._figures is not None  # the curves of its page's figure, kept from the run


def test_diagnose_report_is_a_typed_dict_like_object():
    r = sc.diagnose(str(REPO / "data" / "paper_story.csv"), refine=False)
    assert type(r) is sc.DiagnoseReport and isinstance(r, sc.Result)
    props = {k for k, v in vars(sc.DiagnoseReport).items() if isinstance(v, property)}
    assert set(r) <= props, set(r) - props
    assert r.verdict == r["verdict"] == "effects_found"
    assert r.effects == [f["effect"] for f in r["findings"]]
    assert r.effects[0] == "crank_viscous_damping"
    assert r.parameters == sc.Params(r["extended"]["parameters"])
    assert set(sc.DiagnoseReport.__required_keys__) == set(r)
    assert pickle.loads(pickle.dumps(r)) == r
    assert sc.DiagnoseReport.from_json(r.to_json()) == r
    assert repr(r).startswith("DiagnoseReport(verdict='effects_found', effects=[")


def test_a_result_keeps_its_figures_in_copies_not_in_pickles_or_json():
    fit = sc.identify(sc.simulate(t_end=0.5), method="rls")
    kept = fit._figures
    assert type(kept).__name__ == "Figures"
    for other in (copy.copy(fit), copy.deepcopy(fit)):
        assert type(other) is sc.IdentifyResult and other == fit
        assert other._figures is kept  # immutable: shared
    assert copy.deepcopy(fit)["estimate"] is not fit["estimate"]
    for other in (
        pickle.loads(pickle.dumps(fit)),
        sc.IdentifyResult.from_json(fit.to_json()),
        sc.IdentifyResult(fit),
    ):
        assert type(other) is sc.IdentifyResult and other == fit
        assert other._figures is None
    page = sc.report_html(fit)
    assert 'id="fig-identify_compare"' in page and "carries no curves" not in page
    alone = sc.report_html(pickle.loads(pickle.dumps(fit)))
    assert "<svg" not in alone and "carries no curves" in alone
    # The figures belong to their kind of result.
    r = sc.diagnose(str(REPO / "data" / "paper_story.csv"), refine=False)
    wrong = sc.IdentifyResult._with_figures(fit, r._figures)
    with pytest.raises(ValueError, match="not those of this report"):
        sc.report_html(wrong)


def test_a_trace_is_an_input_profile_as_its_csv_is(tmp_path):
    """simulate(input=trace) replays the trace's iq exactly as `csv:` reads its CSV."""
    chirp = sc.simulate(input="chirp:amp=0.6,f0=0.2,f1=3", t_end=1.0, dt=0.002, hold=True)
    path = tmp_path / "chirp.csv"
    chirp.to_csv(path)
    for kwargs in (dict(), dict(method="adaptive", rtol=1e-9), dict(dt=0.0005, hold=True)):
        from_file = sc.simulate(input=f"csv:{path}", t_end=1.0, **kwargs)
        for given in (chirp, sc.read_trace(path), {"t": chirp.t, "iq": chirp.iq}):
            run = sc.simulate(input=given, t_end=1.0, **kwargs)
            assert run == from_file and run.stats == from_file.stats, kwargs
    # Held at the trace's own samples, the replay is the run that made it.
    again = sc.simulate(input=chirp, t_end=1.0, dt=0.002)
    assert np.array_equal(again.theta, chirp.theta) and np.array_equal(again.iq, chirp.iq)
    # 0 before the first sample, the last value holds (a trace that starts at 0.5 s).
    late = sc.Trace(t=[0.5, 0.6], theta=[0.0, 0.0], iq=[0.4, -0.4])
    # (samples every 0.1 s, RK4 in 5 ms steps: a 0.1 s step would turn the crank over a
    # radian, which RK4 refuses)
    run = sc.simulate(input=late, t_end=1.0, dt=0.1, steps_per_sample=20)
    assert list(run.iq) == [0.0] * 5 + [0.4] + [-0.4] * 5
    assert run.stats["breakpoints"] == 2
    # What a csv: table refuses, and what is not a trace.
    with pytest.raises(ValueError, match="needs `t` and `iq`"):
        sc.simulate(input={"t": chirp.t, "theta": chirp.theta})
    with pytest.raises(ValueError, match="not greater than the previous"):
        sc.simulate(input={"t": [0.0, 0.2, 0.1], "iq": [0.0, 0.1, 0.2]})
    with pytest.raises(ValueError, match="`iq`.*not finite"):
        sc.simulate(input={"t": [0.0, 0.1], "iq": [0.0, np.nan]})
    with pytest.raises(ValueError, match="implausibly large"):
        sc.simulate(input={"t": [0.0, 0.1], "iq": [0.0, 2e9]})
    with pytest.raises(ValueError, match="`t` has 2 samples and `iq` 1"):
        sc.simulate(input={"t": [0.0, 0.1], "iq": [0.0]})
    with pytest.raises(TypeError, match="input must be an input spec .* or a trace"):
        sc.simulate(input=[0.4, 0.4])


def test_a_trace_goes_wherever_a_path_or_a_dict_goes(tmp_path):
    fx = {"crank_viscous_damping": {"c_d": 3e-4}}
    run = sc.simulate(effects=fx, t_end=2.0, dt=0.02, noise_omega=0.01, seed=1)
    path = tmp_path / "run.csv"
    run.to_csv(path)
    read = sc.read_trace(path)
    as_dict = {k: run[k] for k in run.channels}
    fits = [sc.identify(x, method="rls", with_damping=True) for x in (run, read, path, as_dict)]
    assert all(f.estimate == fits[0].estimate for f in fits)
    # A Trace read from a file carries the reader's notes as the file does.
    noted = tmp_path / "noted.csv"
    lines = run.to_csv().splitlines()
    noted.write_text("# logged by hand\n" + "\n".join(lines) + "\n")
    by_path = sc.identify(noted, method="rls")
    by_trace = sc.identify(sc.read_trace(noted), method="rls")
    assert by_path.inputs[0]["notes"] == by_trace.inputs[0]["notes"] == ["skipped 1 comment line"]
    assert by_trace.inputs[0]["file"] == "trace" and by_trace.estimate == by_path.estimate
    r = sc.diagnose(sc.read_trace(noted), effects="crank_viscous_damping", refine=False)
    assert r.notes[0] == "trace: skipped 1 comment line"
    # The input profile (simulate(input=...)) and the plots take one too.
    assert sc.simulate(input=read, t_end=2.0, dt=0.02) == sc.simulate(
        input=f"csv:{path}", t_end=2.0, dt=0.02
    )
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from slidercrank import plot

    fig = plot.compare(read, [("simulated", run)])
    assert [len(ax.lines) for ax in fig.axes] == [2, 2]
    both = sc.identify([run, path], method="rls")
    assert [i["file"] for i in both.inputs] == ["traces[0]", str(path)]
    reports = [
        sc.diagnose(x, effects=["crank_viscous_damping"], refine=False) for x in (run, path)
    ]
    assert reports[0].effects == reports[1].effects == ["crank_viscous_damping"]
    assert reports[0]["findings"] == reports[1]["findings"]
    r = sc.diagnose(run, validate=read, effects="crank_viscous_damping", refine=False)
    assert [d["role"] for d in r.data] == ["estimation", "holdout"]
    # Params and results go where params dicts go.
    assert sc.simulate(r.parameters, t_end=0.1) == sc.simulate(r["extended"]["parameters"], t_end=0.1)
    fit = sc.identify(run, params=sc.Params.paper(), method="rls", with_damping=True)
    assert fit.estimate == fits[0].estimate
    from slidercrank.fleet import identify_many

    many = identify_many([run, read, [run, path]], method="rls")
    assert [type(f) for f in many] == [sc.IdentifyResult] * 3
    assert many[0].estimate == many[1].estimate
    with pytest.raises(TypeError, match="one per mechanism"):
        identify_many(run)
    with pytest.raises(TypeError, match="one per mechanism"):
        identify_many(path)
