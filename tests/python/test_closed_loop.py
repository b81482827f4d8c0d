"""The axis in closed loop from Python: simulate_closed_loop, identify_axis (IDIM-LS, IDIM-IV,
DIDIM) and diagnose_axis with the records' controller, against the EMPS records and exact
physics; bad arguments raise ValueError/TypeError naming the argument."""

import inspect
import json
import math
import subprocess

import numpy as np
import pytest

import slidercrank as sc
import slidercrank._slidercrank as core
from test_cli import find_sc

METHODS = ("idim-ls", "idim-iv", "didim")


@pytest.fixture(scope="module")
def emps(repo):
    return repo / "data" / "emps"


@pytest.fixture(scope="module")
def estimation(emps):
    """The EMPS estimation record as arrays (columns t, q, q_ref, force)."""
    path = emps / "emps_estimation.csv"
    with open(path) as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {name: np.ascontiguousarray(data[:, i]) for i, name in enumerate(names)}


def without_wall_time(value):
    """A result with every `elapsed_s` (at any depth) left out, to compare with the CLI's."""
    if isinstance(value, dict):
        return {k: without_wall_time(v) for k, v in value.items() if k != "elapsed_s"}
    if isinstance(value, list):
        return [without_wall_time(v) for v in value]
    return value


def rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


def pd_axis(f_0=6.0, kind="pd", ki=0.0):
    """A frictionless-but-viscous axis with an offset force, under a PD (or PID) loop in N."""
    ctrl = {"kind": kind, "kp": 20.0, "kv": 30.0, "gain": 2.0}
    if ki:
        ctrl["ki"] = ki
    return {
        "kind": "axis",
        "mechanism": {"m": 10.0},
        "effects": {"viscous_friction": {"f_v": 40.0}, "offset_force": {"f_0": f_0}},
        "controller": ctrl,
    }


def test_the_new_functions_are_python_functions_with_the_cores_arguments():
    for name in ("simulate_closed_loop", "identify_axis", "diagnose_axis"):
        py, native = getattr(sc, name), getattr(core, name)
        assert inspect.isfunction(py) and name in sc.__all__, name
        ours = inspect.signature(py).parameters
        theirs = inspect.signature(native).parameters
        assert list(ours) == list(theirs), name
        for arg, p in theirs.items():
            assert ours[arg].default == p.default, (name, arg)
            assert ours[arg].kind == p.kind, (name, arg)
    kinds = inspect.signature(sc.diagnose_axis).parameters
    for arg in ("params", "added_drive"):
        assert kinds[arg].kind == inspect.Parameter.KEYWORD_ONLY and kinds[arg].default is None


def test_the_emps_model_in_closed_loop_follows_the_record(emps, estimation, tmp_path):
    """The published model under the EMPS controller, replaying the record's reference from its
    first state, follows the measured q to within 5 um RMS (1.6 um; the loop's own tracking
    error is 0.58 mm RMS) and the logged force to within 5 N RMS, bit for bit as
    `sc simulate --reference` does."""
    rec = estimation
    q0 = float(rec["q"][0])
    qd0 = float((rec["q"][1] - rec["q"][0]) / (rec["t"][1] - rec["t"][0]))
    params = emps / "emps_closed_loop.json"
    run = sc.simulate_closed_loop(params, rec["q_ref"], rec["t"], q0=q0, qd0=qd0)
    assert list(run) == ["t", "q", "q_true", "qd", "u", "q_ref", "stats"]
    n = len(rec["t"])
    for key in ("t", "q", "q_true", "qd", "u", "q_ref"):
        assert run[key].dtype == np.float64 and run[key].shape == (n,), key
    assert np.array_equal(run["t"], rec["t"]) and np.array_equal(run["q_ref"], rec["q_ref"])
    e_q = rms(run["q_true"] - rec["q"])
    assert e_q < 5e-6 and e_q < 0.01 * rms(rec["q"] - rec["q_ref"]), e_q
    assert rms(run["q"] - rec["q"]) < 5e-6
    assert np.max(np.abs(run["q"] - rec["q"])) < 1e-4
    # the controller reads the encoder's 5e-8 m lattice
    assert np.max(np.abs(run["q"] - run["q_true"])) <= 2.5e-8 + 1e-15
    assert rms(run["u"] - rec["force"]) < 5.0
    # |u| <= u_max = 10 V * 35.15 N/V
    assert np.max(np.abs(run["u"])) <= 351.5065188248547
    assert run["stats"]["steps"] >= n - 1 and run["stats"]["events"] > 0  # static friction
    # from rest at the first position it still follows the record
    rest = sc.simulate_closed_loop(params, rec["q_ref"], rec["t"], q0=q0)
    assert rms(rest["q"] - rec["q"]) < 5e-6
    # the same params as a dict and as JSON text give the same run
    text = params.read_text()
    for p in (json.loads(text), text, str(params)):
        again = sc.simulate_closed_loop(p, rec["q_ref"], rec["t"], q0=q0, qd0=qd0)
        assert np.array_equal(again["q"], run["q"]) and np.array_equal(again["u"], run["u"])
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    out = tmp_path / "cl.csv"
    proc = subprocess.run(
        [str(exe), "simulate", "--params", str(params), "--reference",
         str(emps / "emps_estimation.csv"), "--out", str(out)],
        capture_output=True, text=True,
    )
    if proc.returncode != 0 and "--reference" in proc.stderr:
        pytest.skip(f"{exe} predates sc simulate --reference")
    assert proc.returncode == 0, proc.stderr
    names = out.read_text().split("\n", 1)[0].split(",")
    cli = np.loadtxt(out, delimiter=",", skiprows=1)
    assert names == ["t", "q", "q_ref", "u", "qd", "q_true"]
    for i, name in enumerate(names):
        assert np.array_equal(cli[:, i], run[name]), name


def test_a_pd_loop_against_an_offset_force_leaves_f0_over_gain_kv_kp():
    """At rest the PD law's force gain kv kp e balances f_0: the steady error is
    f_0 / (gain kv kp) = 6 / (2 30 20) = 5 mm, exactly; an integral action removes it."""
    q_ref = np.full(6000, 0.05)
    run = sc.simulate_closed_loop(pd_axis(), q_ref)
    assert np.allclose(run["t"], np.arange(6000) * 1e-3, rtol=0, atol=1e-12)
    expected = 6.0 / (2.0 * 30.0 * 20.0)
    e = 0.05 - run["q_true"][-1]
    assert abs(e - expected) < 1e-6 * expected, (e, expected)
    assert abs(run["qd"][-1]) < 1e-9
    # the force at rest holds the offset: u = -f_0 ... the law's force equals +f_0 against it
    assert abs(run["u"][-1] - 6.0) < 1e-5
    # the error does not depend on the sample period; it scales with f_0
    half = sc.simulate_closed_loop(pd_axis(f_0=3.0), q_ref[::2], dt=2e-3)
    assert abs(0.05 - half["q_true"][-1] - expected / 2) < 1e-6 * expected
    pid = sc.simulate_closed_loop(pd_axis(kind="pid", ki=50.0), q_ref)
    assert abs(0.05 - pid["q_true"][-1]) < 1e-3 * expected


def test_sensor_noise_enters_the_loop_and_the_seed_repeats_it():
    q_ref = 0.01 * np.sin(np.arange(1000) * 1e-3 * 2 * np.pi)
    quiet = sc.simulate_closed_loop(pd_axis(), q_ref)
    a = sc.simulate_closed_loop(pd_axis(), q_ref, sensor_noise=1e-5, seed=3)
    b = sc.simulate_closed_loop(pd_axis(), q_ref, sensor_noise=1e-5, seed=3)
    c = sc.simulate_closed_loop(pd_axis(), q_ref, sensor_noise=1e-5, seed=4)
    assert np.array_equal(a["u"], b["u"]) and not np.array_equal(a["u"], c["u"])
    assert np.count_nonzero(a["u"] != quiet["u"]) > 900
    # 10 RK4 steps per sample: the same loop, more accurately
    fine = sc.simulate_closed_loop(pd_axis(), q_ref, steps_per_sample=10)
    assert fine["stats"]["steps"] >= 10 * (len(q_ref) - 1)
    assert np.max(np.abs(fine["q_true"] - quiet["q_true"])) < 1e-6


def test_an_added_drive_is_volts_at_the_drive():
    """added_drive is in the controller's drive units: the force is gain times it on top."""
    q_ref = np.zeros(500)
    pulse = np.where((np.arange(500) >= 100) & (np.arange(500) < 200), 5.0, 0.0)
    run = sc.simulate_closed_loop(pd_axis(f_0=0.0), q_ref, added_drive=pulse)
    quiet = sc.simulate_closed_loop(pd_axis(f_0=0.0), q_ref)
    assert np.all(quiet["u"] == 0.0)
    assert run["u"][100] == pytest.approx(2.0 * 5.0)  # gain 2 N per unit, from rest
    assert np.max(np.abs(run["q_true"])) > 1e-4


def test_didim_and_idim_iv_agree_with_idim_ls_on_emps(emps, tmp_path):
    est = str(emps / "emps_estimation.csv")
    params = emps / "emps_closed_loop.json"
    fits = {m: sc.identify_axis(est, method=m, params=params) for m in METHODS}
    ls = fits["idim-ls"]
    assert set(ls["estimates"]) == {"m", "f_v", "f_c", "f_0"}
    assert abs(ls["estimates"]["m"] - 95.1) < 1.0
    assert "converged" not in ls and "iterations" not in ls
    for method, fit in fits.items():
        assert fit["method"] == method
        assert fit["parameters"]["kind"] == "axis"
        [cl] = fit["closed_loop"]
        assert cl["rms_position"] < 5e-6, (method, cl)
        if method == "idim-ls":
            continue
        assert fit["converged"] is True and 1 <= len(fit["iterations"]) <= 10, method
        for k, v in ls["estimates"].items():
            assert abs(fit["estimates"][k] - v) < 2 * ls["stderr"][k], (method, k)
    # without params IDIM-LS is the same fit, with no closed-loop judgement
    bare = sc.identify_axis(est)
    assert bare["estimates"] == ls["estimates"] and "closed_loop" not in bare
    # the identified model runs in closed loop once the controller is added
    model = dict(fits["didim"]["parameters"])
    model["controller"] = json.loads(params.read_text())["controller"]
    run = sc.simulate_closed_loop(model, np.zeros(100))
    assert np.all(np.isfinite(run["q"]))
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    out = tmp_path / "cli.json"
    proc = subprocess.run(
        [str(exe), "identify", "--mechanism", "axis", "--method", "didim", "--params",
         str(params), est, "--out", str(out)],
        capture_output=True, text=True,
    )
    if proc.returncode != 0 and "didim" in proc.stderr:
        pytest.skip(f"{exe} predates --method didim")
    assert proc.returncode == 0, proc.stderr
    cli = json.loads(out.read_text())
    assert without_wall_time(cli) == without_wall_time(fits["didim"])


def test_identify_axis_returns_a_typed_result_that_round_trips(emps, tmp_path):
    """identify_axis's dict is an AxisIdentifyResult: every key an attribute (the optional
    lists [] when absent), the TypedDict's keys, JSON and pickle round trips, an HTML page, and
    parameters that go back in as a reference and, with the controller, into the loop."""
    import pickle

    est = str(emps / "emps_estimation.csv")
    params = emps / "emps_closed_loop.json"
    for method, kwargs in (("idim-ls", {}), ("didim", {"params": params})):
        fit = sc.identify_axis(est, method=method, **kwargs)
        assert type(fit) is sc.AxisIdentifyResult and isinstance(fit, sc.Result), method
        props = {k for k, v in vars(sc.AxisIdentifyResult).items() if isinstance(v, property)}
        assert set(fit) <= props, set(fit) - props
        for key in fit:
            assert getattr(fit, key) is fit[key], key
        required = set(sc.AxisIdentifyResult.__required_keys__)
        assert required <= set(fit), required - set(fit)
        assert set(fit) - required <= set(sc.AxisIdentifyResult.__optional_keys__)
        assert sc.AxisIdentifyResult.from_json(fit.to_json()) == fit
        assert pickle.loads(pickle.dumps(fit)) == fit
        assert type(fit.to_dict()) is dict and fit.to_dict() == fit
        assert repr(fit).startswith(f"AxisIdentifyResult(method='{method}', estimates=")
        assert "<html" in sc.report_html(fit).lower()
    ls = sc.identify_axis(est)
    assert ls.iterations == [] and ls.converged is None and ls.closed_loop == []
    # IDIM-LS carries its derivative sensitivity (the cutoff lowered 1.5 times), folded into
    # its standard errors; on EMPS's fine encoder the shifts are under 1 % of them
    sens = ls.derivative_sensitivity
    assert sens["alternate_cutoff_hz"] == pytest.approx(sens["cutoff_hz"] / 1.5)
    for k, d in sens["shift"].items():
        assert abs(d) < 0.01 * ls.stderr[k], k
        assert ls.stderr[k] >= ls.stderr_white[k], k
    assert fit.derivative_sensitivity is None  # DIDIM
    assert fit.converged is True and fit.iterations and fit.closed_loop
    # parameters: the axis model, which diagnose_axis takes as its reference
    assert ls.parameters["kind"] == "axis" and "controller" not in ls.parameters
    out = tmp_path / "fit.json"
    out.write_text(ls.to_json())
    assert sc.AxisIdentifyResult.from_json(out).estimates == ls.estimates
    r = sc.diagnose_axis(est, validate=str(emps / "emps_validation_pulses.csv"),
                        reference=ls.parameters)
    got = {k: v["value"] for k, v in r.reference["parameters"].items()}
    for k, v in ls.estimates.items():
        assert got[k] == pytest.approx(v, rel=0.05), k


def test_noise_in_the_loop_biases_least_squares_and_didim_removes_it():
    """The EMPS model under its controller with 10 um of noise on the position the controller
    reads: the force responds to the noise, so IDIM-LS underestimates the mass by ~20 kg (3
    of its fit's own standard errors), while IDIM-IV and DIDIM converge on the simulated model
    (the simulation's dict is a record as it is). IDIM-LS's derivative sensitivity (the fit
    with the cutoff lowered) moves the mass up by most of its bias, and the reported standard
    error, which folds that shift in, covers the bias."""
    axis = {
        "kind": "axis",
        "mechanism": {"m": 95.1},
        "effects": {"viscous_friction": {"f_v": 203.5}, "coulomb_friction": {"f_c": 20.4},
                    "offset_force": {"f_0": -3.2}},
        "controller": {"kind": "pd", "kp": 160.18, "kv": 243.45, "gain": 35.15,
                       "velocity_taps": 2},
    }
    truth = {"m": 95.1, "f_v": 203.5, "f_c": 20.4, "f_0": -3.2}
    t = np.arange(2001) * 1e-3
    for seed in (1, 2):
        run = sc.simulate_closed_loop(axis, 0.05 * (1 - np.cos(2 * np.pi * t)),
                                      sensor_noise=1e-5, seed=seed)
        ls = sc.identify_axis(run, params=axis)
        bias = truth["m"] - ls["estimates"]["m"]
        se, shift = ls["stderr"]["m"], ls["derivative_sensitivity"]["shift"]["m"]
        own = math.sqrt(se * se - shift * shift)  # the fit's own standard error
        assert bias > 2.5 * own, ls["estimates"]
        assert 0.5 * bias < shift < bias and bias < 3 * se, (bias, shift, se)
        for method in ("idim-iv", "didim"):
            fit = sc.identify_axis(run, method=method, params=axis)
            assert fit["converged"] is True, method
            for k, v in truth.items():
                assert abs(fit["estimates"][k] - v) < 3 * fit["stderr"][k], (method, k)
        # the effects as a comma-separated str
        again = sc.identify_axis(run, "viscous_friction,coulomb_friction,offset_force")
        assert again["estimates"] == ls["estimates"]


def test_closed_loop_methods_need_the_controller(emps, estimation):
    est = str(emps / "emps_estimation.csv")
    no_controller = emps / "emps_reference.json"
    for method in ("idim-iv", "didim"):
        with pytest.raises(ValueError, match=f'method="{method}".*controller'):
            sc.identify_axis(est, method=method)
        with pytest.raises(ValueError, match="controller"):
            sc.identify_axis(est, method=method, params=no_controller)
    with pytest.raises(ValueError, match="added_drive.*controller"):
        sc.identify_axis(est, added_drive="pulses")
    with pytest.raises(ValueError, match="controller"):
        sc.simulate_closed_loop(no_controller, estimation["q_ref"])
    with pytest.raises(ValueError, match="added_drive.*controller"):
        sc.diagnose_axis(est, added_drive="pulses")
    # a closed-loop method needs the records' q_ref
    bare = {k: estimation[k] for k in ("t", "q", "force")}
    with pytest.raises(ValueError, match="q_ref"):
        sc.identify_axis(bare, method="didim", params=emps / "emps_closed_loop.json")


def test_diagnose_axis_in_closed_loop_compares_the_three_methods(emps, tmp_path):
    est = str(emps / "emps_estimation.csv")
    val = str(emps / "emps_validation_pulses.csv")
    params = emps / "emps_closed_loop.json"
    r = sc.diagnose_axis(est, validate=val, params=params, added_drive="pulses")
    assert type(r) is sc.AxisDiagnoseReport
    closed = r["closed_loop"]
    assert closed["chosen"] in METHODS
    # the reference's controller is used when params has none, as the CLI does
    again = sc.diagnose_axis(est, validate=val, reference=params, added_drive="pulses")
    assert again["closed_loop"]["chosen"] == closed["chosen"]
    # without a controller there is no closed-loop section
    assert "closed_loop" not in sc.diagnose_axis(est, validate=val)
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    out = tmp_path / "cli.json"
    proc = subprocess.run(
        [str(exe), "diagnose", "--mechanism", "axis", est, "--validate", val, "--params",
         str(params), "--added-drive", "pulses", "--out", str(out)],
        capture_output=True, text=True,
    )
    if proc.returncode != 0 and "--added-drive" in proc.stderr + proc.stdout:
        pytest.skip(f"{exe} predates diagnose --params/--added-drive")
    assert proc.returncode == 0, proc.stderr
    cli = json.loads(out.read_text())
    assert without_wall_time(cli) == without_wall_time(dict(r))


@pytest.mark.parametrize(
    "kwargs, error, pattern",
    [
        (dict(q_ref=np.zeros((3, 4))), ValueError, "q_ref.*one-dimensional"),
        (dict(q_ref="abc"), TypeError, "q_ref"),
        (dict(q_ref=[0.0, math.nan, 0.0]), ValueError, "q_ref"),
        (dict(q_ref=[0.0]), ValueError, "two samples"),
        (dict(t=[0.0, 1e-3]), ValueError, "q_ref"),
        (dict(t=[0.0, 1e-3, 3e-3]), ValueError, "uniform"),
        (dict(t=[[0.0, 1e-3, 2e-3]]), ValueError, "`t`"),
        (dict(dt=0.0), ValueError, "dt"),
        (dict(dt=math.nan), ValueError, "dt"),
        (dict(dt="1e-3"), TypeError, "dt"),
        (dict(q0=math.inf), ValueError, "q0"),
        (dict(qd0="x"), TypeError, "qd0"),
        (dict(added_drive=[1.0, 2.0]), ValueError, "added_drive"),
        (dict(added_drive=[1.0, math.nan, 0.0]), ValueError, "added_drive"),
        (dict(sensor_noise=-1.0), ValueError, "sensor_noise"),
        (dict(seed=-1), ValueError, "seed"),
        (dict(seed=1.5), TypeError, "seed"),
        (dict(steps_per_sample=0), ValueError, "steps_per_sample"),
        (dict(steps_per_sample=2**40), ValueError, "steps_per_sample"),
        (dict(steps_per_sample="2"), TypeError, "steps_per_sample"),
        (dict(params=None), TypeError, "params"),
        (dict(params=42), TypeError, "params"),
        (dict(params="{not json"), ValueError, "params"),
        (dict(params={"kind": "axis", "mechanism": {"m": 1.0},
                      "controller": {"kind": "pd", "kp": -1.0, "kv": 1.0}}),
         ValueError, r"controller\.kp"),
        (dict(params={"kind": "axis", "mechanism": {"m": 1.0},
                      "controller": {"kind": "pd", "kp": 1.0, "kv": 1.0, "ki": 2.0}}),
         ValueError, r"controller\.ki"),
        (dict(params={"kind": "axis", "mechanism": {"m": 1.0},
                      "controller": {"kind": "pd", "kp": 1.0}}),
         ValueError, "kv"),
        (dict(params=sc.paper_params()), ValueError, "slider_crank"),
        (dict(params="no/such/file.json"), FileNotFoundError, "no/such/file.json"),
    ],
)
def test_bad_simulate_arguments_raise_naming_them(kwargs, error, pattern):
    args = dict(params=pd_axis(), q_ref=[0.0, 0.0, 0.0])
    args.update(kwargs)
    with pytest.raises(error, match=pattern):
        sc.simulate_closed_loop(args.pop("params"), args.pop("q_ref"), **args)


def test_an_unstable_loop_is_a_simulation_error():
    wild = pd_axis()
    wild["controller"].update(kp=1e6, kv=1e6)
    with pytest.raises(sc.SimulationError):
        sc.simulate_closed_loop(wild, np.full(2000, 0.01))


@pytest.mark.parametrize(
    "kwargs, error, pattern",
    [
        (dict(records=42), TypeError, "records"),
        (dict(records=[]), ValueError, "records is empty"),
        (dict(records={"t": [0.0, 1.0]}), ValueError, "missing q"),
        (dict(effects=["nope"]), ValueError, "nope"),
        (dict(effects=42), TypeError, "effects"),
        (dict(method="varpro"), ValueError, "idim-ls"),
        (dict(method=3), TypeError, "method"),
        (dict(params=42), TypeError, "params"),
        (dict(params=sc.paper_params()), ValueError, "slider_crank"),
        (dict(decimate=-1), ValueError, "decimate"),
        (dict(decimate=0), ValueError, "decimate"),
        (dict(decimate=2.5), TypeError, "decimate"),
        (dict(cutoff=-5.0), ValueError, "cutoff"),
        (dict(held_force="yes"), TypeError, "held_force"),
    ],
)
def test_bad_identify_arguments_raise_naming_them(kwargs, error, pattern):
    t = np.arange(2000) * 1e-3
    q = 0.05 * np.sin(2 * np.pi * t)
    args = dict(records={"t": t, "q": q, "u": np.gradient(np.gradient(q, t), t)})
    args.update(kwargs)
    with pytest.raises(error, match=pattern):
        sc.identify_axis(args.pop("records"), **args)


def test_bad_diagnose_arguments_raise_naming_them(emps):
    est = str(emps / "emps_estimation.csv")
    with pytest.raises(TypeError, match="params"):
        sc.diagnose_axis(est, params=42)
    with pytest.raises(ValueError, match="params"):
        sc.diagnose_axis(est, params={"kind": "axis", "mechanism": {"m": -1.0}})
    with pytest.raises(ValueError, match="decimate"):
        sc.diagnose_axis(est, decimate=-3)
    with pytest.raises(TypeError):
        sc.diagnose_axis(est, added_drive=7)
