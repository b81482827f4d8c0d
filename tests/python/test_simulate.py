"""simulate(): the paper's reference run, the result's shape, the integrators."""

import numpy as np
import pytest

import slidercrank as sc
from conftest import OMEGA_END, THETA_END

CHANNELS = ["t", "theta", "omega", "alpha", "iq", "x_b", "v_b"]
STATS = {
    "steps": int,
    "rejected": int,
    "evaluations": int,
    "events": int,
    "kinks": int,
    "breakpoints": int,
    "h_min": float,
    "h_max": float,
}


def test_defaults_reproduce_the_paper(paper_run):
    assert list(paper_run) == CHANNELS + ["stats"]
    for name in CHANNELS:
        arr = paper_run[name]
        assert isinstance(arr, np.ndarray), name
        assert arr.dtype == np.float64, name
        assert arr.shape == (2001,), name
    assert abs(paper_run["theta"][-1] - THETA_END) < 1e-6
    assert abs(paper_run["omega"][-1] - OMEGA_END) < 1e-5


def test_sample_times_and_initial_state(paper_run):
    np.testing.assert_array_equal(paper_run["t"], np.arange(2001) * 0.001)
    assert paper_run["theta"][0] == 0.0 and paper_run["omega"][0] == 0.0
    np.testing.assert_array_equal(paper_run["iq"], np.full(2001, 0.4))
    assert np.all(np.diff(paper_run["theta"]) > 0)  # the crank turns forward


def test_stats(paper_run):
    stats = paper_run["stats"]
    assert set(stats) == set(STATS)
    for key, typ in STATS.items():
        assert type(stats[key]) is typ, key
    assert stats["steps"] >= 2000 and stats["rejected"] == 0
    assert 0 < stats["h_min"] <= stats["h_max"]
    assert stats["h_max"] == pytest.approx(0.001)


def test_adaptive_agrees_with_rk4(paper_run):
    run = sc.simulate(method="adaptive")
    assert run["t"].shape == (2001,)
    assert abs(run["theta"][-1] - THETA_END) < 1e-6
    assert abs(run["omega"][-1] - OMEGA_END) < 1e-5
    assert abs(run["theta"][-1] - paper_run["theta"][-1]) < 1e-6
    assert run["stats"]["evaluations"] > paper_run["stats"]["evaluations"]


def test_adaptive_tolerances_converge():
    loose = sc.simulate(method="adaptive", rtol=1e-6)
    tight = sc.simulate(method="adaptive", rtol=1e-12, atol=1e-14)
    assert abs(tight["theta"][-1] - THETA_END) < 1e-7
    assert abs(loose["theta"][-1] - tight["theta"][-1]) < 1e-3
    assert tight["stats"]["steps"] > loose["stats"]["steps"]


def test_rk4_substeps_converge_to_the_reference():
    fine = sc.simulate(steps_per_sample=4)
    ref = sc.simulate(method="adaptive", rtol=1e-12)
    base = sc.simulate()
    assert fine["theta"].shape == (2001,)
    assert abs(fine["theta"][-1] - ref["theta"][-1]) < abs(base["theta"][-1] - ref["theta"][-1])


def test_options_shape_the_run():
    run = sc.simulate(t_end=0.5, dt=0.01, theta0=1.0, omega0=-2.0)
    assert run["t"].shape == (51,)
    assert run["t"][-1] == pytest.approx(0.5)
    assert run["theta"][0] == 1.0 and run["omega"][0] == -2.0


def test_input_profiles():
    run = sc.simulate(input="step:t0=0.5,a0=0,a1=0.4", t_end=1.0)
    iq = run["iq"]
    assert np.all(iq[:500] == 0.0) and np.all(iq[500:] == 0.4)
    assert run["stats"]["breakpoints"] == 1
    sine = sc.simulate(input="sine:offset=0.3,amp=0.2,freq=1,phase=0", t_end=1.0)
    np.testing.assert_allclose(sine["iq"], 0.3 + 0.2 * np.sin(2 * np.pi * sine["t"]), atol=1e-15)


def test_csv_input(tmp_path):
    table = tmp_path / "iq.csv"
    table.write_text("t,iq\n0,0.2\n0.25,0.5\n")
    run = sc.simulate(input=f"csv:{table}", t_end=0.5)
    assert run["iq"][0] == 0.2 and run["iq"][-1] == 0.5


def test_fb_readings_differ():
    coulomb = sc.simulate()
    push = sc.simulate(fb_reading="constant-push")
    np.testing.assert_array_equal(sc.simulate(fb_reading="constant_push")["theta"], push["theta"])
    # The literal reading of the paper gives theta(2 s) = 29.5848 rad (sc-core, dynamics.rs).
    assert push["theta"][-1] == pytest.approx(29.5848, abs=1e-3)
    assert coulomb["theta"][-1] != push["theta"][-1]


def test_results_are_independent_arrays(paper_run):
    run = sc.simulate()
    run["theta"][:] = 0.0  # writable, and owned by this result only
    assert sc.simulate()["theta"][-1] == paper_run["theta"][-1]


def test_measurement_options_match_the_cli_semantics():
    import math

    kw = dict(dt=0.02, t_end=1.0, counts_per_rev=4096, noise_theta=1e-3, noise_omega=0.01,
              drop=["alpha", "slider"], seed=4)
    a = sc.simulate(**kw)
    b = sc.simulate(**kw)
    assert set(a) == {"t", "theta", "omega", "iq", "stats"}
    np.testing.assert_array_equal(a["theta"], b["theta"])
    c = sc.simulate(**{**kw, "seed": 5})
    assert not np.array_equal(a["theta"], c["theta"])
    q = 2 * math.pi / 4096
    clean = sc.simulate(dt=0.02, t_end=1.0, counts_per_rev=4096)
    counts = clean["theta"] / q
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    with pytest.raises(ValueError, match="drop"):
        sc.simulate(drop=["gremlin"])
    with pytest.raises(ValueError, match="noise"):
        sc.simulate(noise_theta=-1.0)
