"""slidercrank.identify: the same computation and result as `sc identify`."""

import inspect
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import slidercrank as sc
from test_cli import find_sc

REPO = Path(__file__).resolve().parents[2]
SEC52 = "data/paper_sec52.csv"  # relative to REPO: the CLI and the wheel get the same string
TRUTH = {"m1": 0.232, "m2": 0.332, "m3": 0.600, "r": 0.030, "l": 0.217}


@pytest.fixture(autouse=True)
def in_repo(monkeypatch):
    """Run from the repository root, so that the relative trace path names the same file."""
    monkeypatch.chdir(REPO)


@pytest.fixture(scope="module")
def sc_identify_bin():
    exe = find_sc()
    if exe is None:
        pytest.skip("no sc binary (cargo build -p sc-cli builds target/debug/sc)")
    usage = subprocess.run(
        [str(exe), "identify", "--help"], capture_output=True, text=True, timeout=60
    )
    if usage.returncode != 0:
        pytest.skip(f"{exe} has no `identify` subcommand yet")
    return exe


def cli_identify(exe, tmp_path, args):
    out = tmp_path / "fit.json"
    proc = subprocess.run(
        [str(exe), "identify", *args, "--no-progress", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=REPO,
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(out.read_text())


def assert_same_report(cli, wheel):
    """Every key and value equal, bit for bit (the JSON floats round-trip), but the timing."""
    assert list(cli) == list(wheel)
    for key in ("estimate", "parameters", "history"):
        assert cli[key] == wheel[key], key
    for key in cli:
        if key != "elapsed_s":
            assert cli[key] == wheel[key], key
    assert wheel["elapsed_s"] > 0


def relative_errors(estimate, truth=TRUTH):
    return {k: abs(v - truth[k]) / truth[k] for k, v in estimate.items() if k in truth}


# --- the CLI and the wheel ----------------------------------------------------------------------


def test_cli_and_wheel_give_the_same_rga_result(sc_identify_bin, tmp_path):
    cli = cli_identify(sc_identify_bin, tmp_path, ["--rga", SEC52, "--seed", "3"])
    wheel = sc.identify(SEC52, method="rga", seed=3)
    assert_same_report(cli, wheel)
    assert wheel["method"] == "rga" and wheel["seed"] == 3
    assert max(relative_errors(wheel["estimate"]).values()) < 1e-9


@pytest.mark.parametrize(
    "args, kwargs",
    [
        (
            ["--method", "rga-paper", "--pop", "20", "--gens", "5", "--seed", "1"],
            dict(method="rga-paper", pop=20, gens=5, seed=1),
        ),
        (["--rls", "--with-damping"], dict(method="rls", with_damping=True)),
        (
            ["--method", "varpro", "--grid", "11", "--bounds", "r=0.01:0.05,l=0.1:0.5"],
            dict(method="varpro", grid=11, bounds={"r": (0.01, 0.05), "l": (0.1, 0.5)}),
        ),
        (
            ["--rga", "--free", "m1,m2,m3", "--no-slider", "--mutation", "0.2", "--d", "2"],
            dict(method="rga", free=["m1", "m2", "m3"], slider=False, mutation=0.2, d=2.0),
        ),
    ],
    ids=["rga-paper", "rls-damping", "varpro-bounds", "free-no-slider"],
)
def test_cli_and_wheel_agree_on_options(sc_identify_bin, tmp_path, args, kwargs):
    cli = cli_identify(sc_identify_bin, tmp_path, [*args, SEC52])
    assert_same_report(cli, sc.identify(SEC52, **kwargs))


def test_cli_and_wheel_agree_on_estimated_derivatives(sc_identify_bin, tmp_path):
    """A trace with theta only: both estimate omega and alpha the same way, with the same note."""
    run = sc.simulate()
    path = tmp_path / "theta_only.csv"
    np.savetxt(
        path,
        np.column_stack([run["t"], run["theta"], run["iq"]]),
        delimiter=",",
        header="t,theta,iq",
        comments="",
        fmt="%.17g",
    )
    cli = cli_identify(sc_identify_bin, tmp_path, ["--rls", str(path)])
    wheel = sc.identify(str(path), method="rls")
    assert_same_report(cli, wheel)
    assert any("derivatives estimated" in n for n in wheel["inputs"][0]["notes"])


# --- methods and traces -------------------------------------------------------------------------


def test_the_result_has_the_documented_keys():
    fit = sc.identify(SEC52, method="rga-paper", pop=20, gens=3)
    required = set(sc.IdentifyResult.__required_keys__)
    assert required <= set(fit) <= required | set(sc.IdentifyResult.__optional_keys__)
    assert fit["history_genes"] == ["m1", "m2", "m3", "r", "l"]
    assert [g["generation"] for g in fit["history"]] == [0, 1, 2, 3]
    assert fit["inputs"] == [{"file": SEC52, "samples": 2001, "notes": []}]


@pytest.mark.parametrize("method", ["rls", "varpro"])
def test_rls_and_varpro_run(method):
    fit = sc.identify(SEC52, method=method)
    assert fit["method"] == method and fit["seed"] is None
    errors = relative_errors(fit["estimate"])
    assert set(errors) == ({"m1", "m2", "m3"} if method == "rls" else set(TRUTH))
    assert max(errors.values()) < 1e-6, errors
    if method == "rls":
        assert len(fit["history"]) == 2001 and len(fit["history"][-1]) == 3


def test_a_simulate_result_identifies_back_the_paper_masses(paper_run):
    fit = sc.identify(paper_run, method="rls")
    assert max(relative_errors(fit["estimate"]).values()) < 1e-6, fit["estimate"]
    assert fit["inputs"][0]["file"] == "trace"
    assert fit["parameters"]["mechanism"]["r"] == 0.03  # fixed, from params


def test_a_dict_without_derivatives_has_them_estimated(paper_run):
    theta_only = {k: paper_run[k] for k in ("t", "theta", "iq")}
    fit = sc.identify([theta_only], method="rls")
    (info,) = fit["inputs"]
    assert info["file"] == "traces[0]" and info["samples"] < 2001
    assert any("derivatives estimated (omega and alpha from theta)" in n for n in info["notes"])
    assert max(relative_errors(fit["estimate"]).values()) < 1e-5, fit["estimate"]


def test_unaligned_arrays_are_read_as_well(paper_run):
    """Dask hands a worker unaligned arrays (pickle protocol 5 buffers): they are copied, not
    read in place (which is undefined, and a panic in a debug build)."""
    n = len(paper_run)
    t = np.frombuffer(bytearray(8 * n + 1), dtype=np.float64, offset=1, count=n)
    t[:] = paper_run["t"]
    assert not t.flags.aligned
    trace = {"t": t, "theta": paper_run["theta"], "omega": paper_run["omega"],
             "alpha": paper_run["alpha"], "iq": paper_run["iq"]}
    aligned = {**trace, "t": paper_run["t"]}
    assert sc.identify(trace, method="rls").estimate == sc.identify(aligned, method="rls").estimate


def test_several_traces_are_fitted_together(paper_run):
    fit = sc.identify([SEC52, Path(SEC52), paper_run], method="rls", with_damping=True)
    assert [i["samples"] for i in fit["inputs"]] == [2001] * 3
    assert set(fit["estimate"]) == {"m1", "m2", "m3", "c_d"}
    assert fit["parameters"]["effects"]["crank_viscous_damping"]["c_d"] == fit["estimate"]["c_d"]


def test_a_seed_gives_the_same_run_and_another_seed_another():
    a = sc.identify(SEC52, method="rga-paper", pop=20, gens=4, seed=7)
    b = sc.identify(SEC52, method="rga-paper", pop=20, gens=4, seed=7)
    c = sc.identify(SEC52, method="rga-paper", pop=20, gens=4, seed=8)
    assert a["history"] == b["history"] and a["estimate"] == b["estimate"]
    assert a["history"] != c["history"]


def test_options_that_do_not_apply_warn():
    with pytest.warns(UserWarning, match="`grid` does not apply to method \"rls\""):
        sc.identify(SEC52, method="rls", grid=5)
    with pytest.warns(UserWarning, match="`c_d` is not free"):
        sc.identify(SEC52, method="rls", bounds={"c_d": (0.0, 1.0)})


def test_warnings_point_at_the_calling_line():
    """The warning names the user's line, not the wrapper's internals: warnings filters by
    module and the printed location work as for a pure-Python function."""
    import warnings

    from slidercrank.fleet import identify_many

    run = sc.simulate(t_end=0.5)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        line = inspect.currentframe().f_lineno + 1
        sc.identify(run, method="rls", grid=5, bounds={"c_d": (0.0, 1.0)})
        identify_many([run], method="rls", pop=10)  # through the fleet's layer too
    assert [str(w.message).split(";")[0] for w in seen] == [
        '`grid` does not apply to method "rls"',
        "bounds of `c_d`: `c_d` is not free",
        '`pop` does not apply to method "rls"',
    ]
    for w in seen:
        assert w.category is UserWarning
        assert w.filename == __file__, (w.filename, str(w.message))
    assert [w.lineno for w in seen] == [line, line, line + 1]
    # A filter on this module's warnings catches them (the module is the caller's).
    with warnings.catch_warnings():
        warnings.filterwarnings("error", category=UserWarning, module="test_identify")
        with pytest.raises(UserWarning, match="grid"):
            sc.identify(run, method="rls", grid=5)


def test_identification_releases_the_gil():
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    thread = threading.Thread(target=ticker)
    thread.start()
    try:
        time.sleep(0.05)
        start = time.perf_counter()
        sc.identify(SEC52, method="rga-paper", pop=200, gens=200)
        end = time.perf_counter()
    finally:
        stop.set()
        thread.join()
    assert end - start > 0.05, "the run was too short to tell"
    inside = [t for t in ticks if start + 0.01 < t < end - 0.01]
    assert len(inside) > 3, f"{len(inside)} ticks during the {end - start:.3f} s run"


# --- errors -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(method="ga"), "unknown method `ga` (known: rga, rga-paper, rls, varpro)"),
        (dict(free="m1,mass"), "invalid free: unknown parameter `mass` (known: m1, m2, m3, r, l"),
        (dict(free=[]), "no parameter is free"),
        (dict(bounds={"r": (0.05, 0.01)}), "invalid bounds of `r`: the lower bound 0.05"),
        (dict(bounds={"rod": (0, 1)}), "invalid bounds: unknown parameter `rod`"),
        (dict(bounds={"r": (0, float("inf"))}), "invalid bounds of `r`: `inf` is not finite"),
        (dict(method="rga", pop=3), "invalid option `pop`: must be an even number >= 2, got 3"),
        (dict(method="rga", gens=0), "invalid option `gens`"),
        (dict(seed=-1), "invalid option `seed`"),
        (dict(method="rls", forgetting=1.5), "invalid option `forgetting`: must be in (0, 1]"),
        (dict(method="varpro", grid=1), "invalid option `grid`"),
        (dict(method="rls", free="m1,r"), "RLS estimates only the linear parameters"),
        (dict(counts_per_rev=-4), "invalid option `counts_per_rev` = -4"),
        (dict(params={"g": 9.81}), "missing field `mechanism`"),
    ],
)
def test_invalid_arguments_raise_value_error(kwargs, message):
    with pytest.raises(ValueError) as err:
        sc.identify(SEC52, **kwargs)
    assert message in str(err.value)


def test_a_missing_file_raises_file_not_found(tmp_path):
    missing = tmp_path / "nope.csv"
    with pytest.raises(FileNotFoundError, match="nope.csv: cannot read"):
        sc.identify(missing)
    with pytest.raises(OSError):
        sc.identify([SEC52, str(missing)])


def test_a_bad_trace_file_names_the_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("t,theta,iq\n" + "".join(f"{i * 1e-3},0,0.4\n" for i in range(20)) + "x,0,0\n")
    with pytest.raises(ValueError, match=r"bad.csv line 22, column 1 \(`t`\)"):
        sc.identify(bad)


@pytest.mark.parametrize(
    "trace, error, message",
    [
        ({"t": np.arange(20.0)}, ValueError, "the required keys `theta`, `iq` are missing"),
        (
            {"t": np.arange(20.0), "theta": np.zeros(19), "iq": np.zeros(20)},
            ValueError,
            "column `theta` has 19 samples but `t` has 20",
        ),
        (
            {"t": np.arange(20.0), "theta": np.zeros((20, 2)), "iq": np.zeros(20)},
            ValueError,
            "`theta` must be one-dimensional, got shape (20, 2)",
        ),
        (
            {"t": np.arange(20.0), "theta": ["a"] * 20, "iq": np.zeros(20)},
            TypeError,
            "`theta` must be a one-dimensional array of numbers",
        ),
        (
            {"t": np.arange(20.0), "theta": np.full(20, np.nan), "iq": np.zeros(20)},
            ValueError,
            "column `theta`, sample 0: NaN is not finite",
        ),
        (
            {"t": np.arange(5.0), "theta": np.zeros(5), "iq": np.zeros(5)},
            ValueError,
            "5 samples found, at least 10 are needed",
        ),
    ],
    ids=["missing-keys", "length", "2-d", "strings", "nan", "too-short"],
)
def test_bad_trace_dicts(trace, error, message):
    with pytest.raises(error) as err:
        sc.identify(trace, method="rls")
    assert message in str(err.value)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(traces=42), "traces must be a path"),
        (dict(traces=[SEC52, 3.5]), "traces[1] must be a path"),
        (dict(traces=SEC52, free=3), "free must be None"),
        (dict(traces=SEC52, bounds=[("r", 0, 1)]), "bounds must be None or a dict"),
        (dict(traces=SEC52, bounds={"r": "0:1"}), 'bounds["r"] must be a pair'),
        (dict(traces=SEC52, pop=20.0), "pop must be an integer"),
        (dict(traces=SEC52, params=42), "params must be None"),
    ],
)
def test_wrong_types_raise_type_error(kwargs, message):
    with pytest.raises(TypeError) as err:
        sc.identify(**kwargs)
    assert message in str(err.value)


def test_an_empty_list_of_traces():
    with pytest.raises(ValueError, match="traces is empty"):
        sc.identify([])


def test_the_ga_is_the_same_for_any_thread_count(tmp_path):
    """rayon's pool is sized once per process: run one with a single thread and compare."""
    code = (
        "import json, slidercrank as sc; "
        f"print(json.dumps(sc.identify({SEC52!r}, method='rga-paper', pop=40, gens=5, seed=2)))"
    )
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=REPO,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    one = json.loads(proc.stdout)
    here = sc.identify(SEC52, method="rga-paper", pop=40, gens=5, seed=2)
    assert one["history"] == here["history"] and one["estimate"] == here["estimate"]


def test_intersample_reading_is_chosen_and_reported():
    """A held chirp with theta alone: auto keeps the held reading (the CLI's --intersample)."""
    run = sc.simulate(input="chirp:amp=0.6,f0=0.2,f1=3", hold=True, drop=["omega", "alpha"])
    auto = sc.identify(run, slider=False)
    assert auto["intersample"]["choice"] == "auto" and auto["intersample"]["used"] == "zoh"
    sse = auto["intersample"]["equation_sse"]
    assert sse["zoh"] < 0.1 * sse["foh"], sse
    assert max(relative_errors(auto["estimate"]).values()) < 0.02
    foh = sc.identify(run, slider=False, intersample="foh")
    assert foh["intersample"] == {"choice": "foh", "used": "foh", "equation_sse": {"foh": sse["foh"]}}
    with pytest.raises(ValueError, match="intersample"):
        sc.identify(run, intersample="bl")
