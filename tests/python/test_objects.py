"""Params, Trace, read_trace, effects: validated value objects that work wherever dicts do,
and pickle."""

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
