"""The installed package: public names, version, typing files, GIL release."""

import inspect
import re
import subprocess
import sys
import threading
import time
import typing
from pathlib import Path

import pytest

import slidercrank as sc
import slidercrank._slidercrank as core

REPO = Path(__file__).resolve().parents[2]


FUNCTIONS = ("simulate", "identify", "diagnose", "diagnose_axis", "check_params", "paper_params",
             "effects")


def test_public_api():
    assert sorted(sc.__all__) == sorted(set(sc.__all__))
    for name in sc.__all__:
        assert hasattr(sc, name), name
    assert sc.SimulationError is core.SimulationError
    assert sc.SimulationError.__module__ == "slidercrank"
    assert {"simulate", "paper_params", "SimulationError", "__version__"} <= set(sc.__all__)


def test_functions_are_python_functions_with_the_cores_arguments():
    """Each public function is a real Python function (its signature and docstring reach
    editors and help()) taking every argument of the compiled function, with its defaults
    (identify's seed: None, which the core reads as 0 without warning for non-GA methods)."""
    for name in FUNCTIONS:
        py, native = getattr(sc, name), getattr(core, name)
        assert inspect.isfunction(py), name
        ours = inspect.signature(py).parameters
        theirs = inspect.signature(native).parameters
        assert list(ours) == list(theirs), name
        for arg, p in theirs.items():
            if (name, arg) != ("identify", "seed"):
                assert ours[arg].default == p.default, (name, arg)
    assert inspect.signature(sc.identify).parameters["seed"].default is None
    hints = {name: typing.get_type_hints(getattr(sc, name))["return"] for name in FUNCTIONS}
    assert hints["simulate"] is sc.Trace
    assert hints["identify"] is sc.IdentifyResult
    assert hints["diagnose"] is sc.DiagnoseReport
    kinds = {n: p.kind for n, p in inspect.signature(sc.identify).parameters.items()}
    assert kinds.pop("traces") == kinds.pop("params") == inspect.Parameter.POSITIONAL_OR_KEYWORD
    assert set(kinds.values()) == {inspect.Parameter.KEYWORD_ONLY}


def test_version_is_the_workspace_version():
    cargo = (REPO / "Cargo.toml").read_text()
    section = cargo.split("[workspace.package]", 1)[1]
    version = re.search(r'^version\s*=\s*"([^"]+)"', section, re.M).group(1)
    assert sc.__version__ == core.__version__ == version


def test_typing_files_are_installed():
    pkg = Path(sc.__file__).parent
    assert (pkg / "py.typed").is_file()
    stub = (pkg / "_slidercrank.pyi").read_text()
    for name in ("def simulate(", "def paper_params(", "class SimulationError", "__version__"):
        assert name in stub, name


def test_compiled_module_is_inside_the_package():
    assert Path(core.__file__).parent == Path(sc.__file__).parent


def test_docstrings():
    assert "slider-crank" in (sc.__doc__ or "")
    assert core.simulate.__doc__ and core.paper_params.__doc__


def test_simulation_releases_the_gil():
    """A Python thread keeps running while simulate() runs in another."""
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
        sc.simulate(t_end=60.0, dt=1e-4)
        end = time.perf_counter()
    finally:
        stop.set()
        thread.join()
    assert end - start > 0.05, "the run was too short to tell"
    inside = [t for t in ticks if start + 0.01 < t < end - 0.01]
    assert inside, f"no tick during the {end - start:.3f} s run: the GIL was held"


def test_concurrent_runs_agree(paper_run):
    results = [None] * 4

    def run(i):
        results[i] = sc.simulate()["theta"][-1]

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [paper_run["theta"][-1]] * 4


def test_stubs_match_the_runtime(tmp_path):
    """mypy's stubtest: every name, signature and default in the .pyi matches the module."""
    pytest.importorskip("mypy.stubtest")
    proc = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "slidercrank"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_package_docstring_examples_run():
    import doctest

    result = doctest.testmod(sc, verbose=False)
    assert result.attempted > 0 and result.failed == 0
