"""Hardening (issue 16) through the wheel: absurd records and parameters are refused with a
message naming the column and sample (or the JSON path) instead of hanging; a missing params
path is a FileNotFoundError, not a JSON error; a Rust panic becomes a Python exception."""

import json
import math
import time

import numpy as np
import pytest

import slidercrank as sc
from slidercrank import _slidercrank


def run_dict():
    run = sc.simulate(t_end=0.5, dt=0.002, input="square:amp=0.4,period=0.25")
    return {k: np.array(run[k]) for k in ("t", "theta", "omega", "alpha", "iq")}


@pytest.mark.parametrize(
    "column, index, value, pattern",
    [
        ("iq", 40, 1e200, r"column `iq`, sample 40: `1e200` is implausibly large"),
        ("theta", 7, 1e308, r"column `theta`, sample 7"),
        ("iq", 9, 1e-320, r"sample 9: `1e-320` is a subnormal"),
    ],
)
@pytest.mark.parametrize("call", ["identify", "diagnose"])
def test_absurd_samples_are_refused_quickly(call, column, index, value, pattern):
    trace = run_dict()
    trace[column][index] = value
    started = time.monotonic()
    with pytest.raises(ValueError, match=pattern):
        getattr(sc, call)([trace])
    assert time.monotonic() - started < 5


def test_microseconds_read_as_seconds_are_refused_with_the_unit():
    trace = run_dict()
    trace["t"] = trace["t"] * 1e6
    with pytest.raises(ValueError, match=r"column `t`.*microseconds"):
        sc.identify([trace], method="rls")


def test_huge_params_are_refused_naming_the_field(paper):
    paper["motor"]["kt"] = 1e300
    with pytest.raises(ValueError, match=r"`motor\.kt` = 1e300.*implausibly large"):
        sc.identify([run_dict()], params=paper, method="rls")


def test_params_as_lists_and_type_errors_name_the_json_path(paper):
    paper["mechanism"] = [0.232, 0.332, 0.6, 0.03, 0.217]
    with pytest.raises(ValueError, match=r"`mechanism`: a list"):
        sc.simulate(paper)
    text = json.dumps(sc.paper_params()).replace('"kt": 0.5652', '"kt": {"v": 1}')
    with pytest.raises(ValueError, match=r"`motor\.kt`: invalid type: map"):
        sc.simulate(text)


def test_a_missing_params_path_given_as_str_is_file_not_found(tmp_path):
    missing = str(tmp_path / "no_such_params.json")
    with pytest.raises(FileNotFoundError, match="no_such_params.json"):
        sc.simulate(missing)
    good = tmp_path / "p.json"
    good.write_text("\ufeff" + json.dumps(sc.paper_params()))  # with a byte-order mark
    assert sc.simulate(str(good), t_end=0.01)["theta"].shape == (11,)


def test_negative_frequencies_and_dense_edges():
    with pytest.raises(ValueError, match=r"key `f0` = -1"):
        sc.simulate(input="chirp:amp=0.4,f0=-1,f1=8")
    started = time.monotonic()
    with pytest.raises(sc.SimulationError, match=r"budget.*discontinuities"):
        sc.simulate(input="square:amp=0.4,period=1e-9", t_end=0.2)
    assert time.monotonic() - started < 5


def test_a_rust_panic_is_a_python_exception_and_the_interpreter_survives():
    with pytest.raises(BaseException, match="forced for the test") as info:
        _slidercrank._panic_for_test("forced for the test")
    assert type(info.value).__name__ == "PanicException"
    # the next call works
    assert math.isfinite(sc.simulate(t_end=0.01)["theta"][-1])


# Ctrl-C (SIGINT) during a long call: the call stops within a fraction of a second with
# KeyboardInterrupt, and the next call runs normally. Each case runs in its own interpreter
# so that the signal reaches nothing else.
_CTRL_C = """
import os, signal, sys, threading, time
# A launcher that runs the suite in the background may leave SIGINT ignored, and Python then
# installs no handler of its own: install it, since Ctrl-C at a terminal is what is tested.
signal.signal(signal.SIGINT, signal.default_int_handler)
import numpy as np
import slidercrank as sc

def long_call():
    {call}

threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
t0 = time.monotonic()
try:
    long_call()
except KeyboardInterrupt:
    took = time.monotonic() - t0
    run = sc.simulate(t_end=0.05)
    print(f"interrupted {{took:.3f}} {{len(run['t'])}}")
    sys.exit(0)
print(f"finished {{time.monotonic() - t0:.3f}}")
sys.exit(1)
"""

_LONG_CALLS = {
    # 3e7 RK4 steps: about 30 s uninterrupted.
    "simulate": "sc.simulate(t_end=300.0, dt=1e-3, steps_per_sample=100)",
    # A long record diagnosed: its simulations are long.
    "diagnose": (
        "run = sc.simulate(t_end=120.0, dt=1e-3, input='multisine:amp=0.5,freqs=1;3;7');"
        "sc.diagnose({k: run[k] for k in ('t', 'theta', 'omega', 'alpha', 'iq')})"
    ),
    # Output-error refinement of a long record.
    "identify": (
        "run = sc.simulate(t_end=120.0, dt=1e-3, input='multisine:amp=0.5,freqs=1;3;7');"
        "sc.identify({k: run[k] for k in ('t', 'theta', 'omega', 'alpha', 'iq')}, refine=True)"
    ),
}


@pytest.mark.parametrize("name", sorted(_LONG_CALLS))
def test_ctrl_c_interrupts_a_long_call(name):
    import subprocess
    import sys

    code = _CTRL_C.format(call=_LONG_CALLS[name])
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    word, took, samples = out.stdout.split()
    assert word == "interrupted"
    # The signal comes at 0.5 s (after the record of diagnose/identify is simulated, which
    # is itself interruptible); the call stops promptly after it.
    assert float(took) < 3.0, out.stdout
    assert samples == "51"


def test_time_scale_reads_a_millisecond_file(tmp_path):
    """A logger's t in milliseconds: refused by the re-simulating diagnosis with the hint,
    read with time_scale=1e-3 as the file in seconds."""
    run = sc.simulate(t_end=0.5, dt=0.002, input="square:amp=0.4,period=0.25")
    seconds = tmp_path / "s.csv"
    run.to_csv(seconds)
    lines = seconds.read_text().splitlines()
    ms = [lines[0]]
    for line in lines[1:]:
        t, rest = line.split(",", 1)
        ms.append(f"{float(t) * 1e3!r},{rest}")
    path = tmp_path / "ms.csv"
    path.write_text("\n".join(ms) + "\n")
    with pytest.raises(ValueError, match=r"time_scale=1e-3"):
        sc.diagnose(str(path))
    tr = sc.read_trace(path, time_scale=1e-3)
    assert any("t converted to seconds" in n for n in tr.notes)
    np.testing.assert_allclose(tr["t"], sc.read_trace(seconds)["t"], rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match="time_scale"):
        sc.read_trace(path, time_scale=-1.0)
