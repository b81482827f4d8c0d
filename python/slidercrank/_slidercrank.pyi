"""Type stubs of the compiled core ``slidercrank._slidercrank`` (built from crates/sc-py).

Use :mod:`slidercrank`: its functions (python/slidercrank/_api.py) have the same arguments,
carry the documentation, and turn these plain dicts into :class:`slidercrank.Trace`,
:class:`slidercrank.IdentifyResult`, :class:`slidercrank.DiagnoseReport` and
:class:`slidercrank.AxisDiagnoseReport`.
"""

import os
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union, final

import numpy.typing as npt

from slidercrank._types import (
    AxisDiagnoseReportDict,
    AxisRecordsLike,
    DiagnoseReportDict,
    IdentifyResultDict,
    ParamsDict,
    ParamsLike,
    SimulationResult,
    TracesLike,
)

__all__ = [
    "Figures",
    "SimulationError",
    "_panic_for_test",
    "__version__",
    "check_params",
    "design_input",
    "diagnose",
    "diagnose_axis",
    "effects",
    "identify",
    "identify_axis",
    "paper_params",
    "read_trace",
    "report_html",
    "simulate",
    "simulate_closed_loop",
]

__version__: str
"""The version of the compiled core (the workspace version of the Rust crates)."""

def _panic_for_test(message: str) -> None:
    """Panic inside Rust with ``message``: a test hook showing that a Rust panic in any call
    surfaces as a Python exception (``pyo3_runtime.PanicException``) and leaves the
    interpreter usable. Not part of the API."""

@final
class Figures:
    """The curves behind the figures of a result's HTML page, which the JSON does not hold:
    what ``identify``, ``diagnose`` and ``diagnose_axis`` return beside the result, and
    :func:`slidercrank.report_html` draws (the result objects keep it as ``_figures``).
    Opaque and immutable; it does not pickle. Not part of the API."""

class SimulationError(RuntimeError):
    """A simulation that could not be completed: a fixed RK4 step could not resolve the motion
    (an exploding run), the state became non-finite, friction events chattered, the step budget
    ran out, or the adaptive step size underflowed. Invalid arguments raise ValueError."""

def simulate(
    params: ParamsLike = None,
    input: Union[str, Mapping[str, Any]] = "const:0.4",
    t_end: float = 2.0,
    dt: float = 0.001,
    method: Literal["rk4", "adaptive"] = "rk4",
    rtol: float = 1e-10,
    atol: Optional[float] = None,
    steps_per_sample: int = 1,
    theta0: float = 0.0,
    omega0: float = 0.0,
    fb_reading: Literal["coulomb", "constant-push", "constant_push"] = "coulomb",
    counts_per_rev: Optional[int] = None,
    noise_theta: float = 0.0,
    noise_omega: float = 0.0,
    drop: Optional[Sequence[Literal["omega", "alpha", "slider"]]] = None,
    seed: int = 0,
    effects: Optional[Mapping[str, Mapping[str, float]]] = None,
    noise: Union[None, float, Tuple[float, float]] = None,
    hold: bool = False,
) -> SimulationResult:
    """The core of :func:`slidercrank.simulate` (documented there): the trace as a plain dict of
    float64 arrays ``t, theta, omega, alpha, iq, x_b, v_b`` and ``stats``."""

def paper_params() -> ParamsDict:
    """The paper's parameters (Sec. 5.1) as a fresh dict with the JSON keys; see
    :func:`slidercrank.paper_params`."""

def identify(
    traces: TracesLike,
    params: ParamsLike = None,
    method: Literal["rga", "rga-paper", "rga_paper", "rls", "varpro"] = "varpro",
    free: Union[None, str, Sequence[str]] = None,
    with_damping: bool = False,
    bounds: Optional[Mapping[str, Tuple[float, float]]] = None,
    seed: Optional[int] = 0,
    pop: Optional[int] = None,
    gens: Optional[int] = None,
    crossover: Optional[float] = None,
    mutation: Optional[float] = None,
    d: Optional[float] = None,
    grid: Optional[int] = None,
    p0: Optional[float] = None,
    forgetting: Optional[float] = None,
    counts_per_rev: Optional[float] = None,
    refine: bool = False,
    slider: bool = True,
    intersample: Literal["zoh", "foh", "auto"] = "auto",
) -> Tuple[IdentifyResultDict, Figures]:
    """The core of :func:`slidercrank.identify` (documented there): the ``sc identify`` JSON
    object as a plain dict, and the curves of its page's figure. ``seed`` is None unless given
    (a given seed warns for a method without one)."""

def diagnose(
    traces: TracesLike,
    params: ParamsLike = None,
    validate: Optional[TracesLike] = None,
    holdout: float = 0.3,
    effects: Union[None, str, Sequence[str]] = None,
    free: Union[None, str, Sequence[str]] = None,
    seed: int = 0,
    max_effects: int = 3,
    refine: bool = True,
    counts_per_rev: Optional[float] = None,
    intersample: str = "zoh",
) -> Tuple[DiagnoseReportDict, Figures]:
    """The core of :func:`slidercrank.diagnose` (documented there): the ``sc diagnose`` report as
    a plain dict, and the curves of its page's figures."""

def design_input(
    report: Union[Mapping[str, Any], str],
    params: ParamsLike = None,
    rivals: Union[None, str, Sequence[str]] = None,
    finding: Optional[int] = None,
    max_current: Optional[float] = None,
    max_speed: Optional[float] = None,
    duration: Optional[float] = None,
    dt: Optional[float] = None,
    omega_measured: Optional[bool] = None,
    seed: int = 0,
    population: int = 24,
    generations: int = 20,
    max_force: Optional[float] = None,
    stroke: Optional[float] = None,
) -> Dict[str, Any]:
    """The core of :func:`slidercrank.design_input` (documented there): the designed input
    ``t``, ``iq`` (float64 arrays; an axis: ``u``), the rivals' ``predictions`` and the
    ``summary`` dict."""

def diagnose_axis(
    records: AxisRecordsLike,
    validate: Optional[AxisRecordsLike] = None,
    reference: Union[None, str, "os.PathLike[str]", Mapping[str, Any]] = None,
    known_force: Optional[str] = None,
    holdout: float = 0.3,
    effects: Union[None, str, Sequence[str]] = None,
    max_effects: int = 5,
    cutoff: Optional[float] = None,
    decimate: Optional[int] = None,
    held_force: bool = False,
    *,
    params: Union[None, str, "os.PathLike[str]", Mapping[str, Any]] = None,
    added_drive: Optional[str] = None,
) -> Tuple[AxisDiagnoseReportDict, Figures]:
    """The core of :func:`slidercrank.diagnose_axis` (documented there): the
    ``sc diagnose --mechanism axis`` report as a plain dict, and the curves of its page's
    figures."""

def simulate_closed_loop(
    params: Union[str, "os.PathLike[str]", Mapping[str, Any]],
    q_ref: npt.ArrayLike,
    t: Optional[npt.ArrayLike] = None,
    *,
    dt: float = 0.001,
    q0: float = 0.0,
    qd0: float = 0.0,
    added_drive: Optional[npt.ArrayLike] = None,
    sensor_noise: float = 0.0,
    seed: int = 0,
    steps_per_sample: int = 1,
) -> Dict[str, Any]:
    """The core of :func:`slidercrank.simulate_closed_loop` (documented there): the closed-loop
    run as a plain dict of float64 arrays ``t, q, q_true, qd, u, q_ref`` and ``stats``."""

def identify_axis(
    records: AxisRecordsLike,
    effects: Union[None, str, Sequence[str]] = None,
    *,
    method: Literal["idim-ls", "idim-iv", "didim"] = "idim-ls",
    params: Union[None, str, "os.PathLike[str]", Mapping[str, Any]] = None,
    added_drive: Optional[str] = None,
    cutoff: Optional[float] = None,
    decimate: Optional[int] = None,
    held_force: bool = False,
) -> Dict[str, Any]:
    """The core of :func:`slidercrank.identify_axis` (documented there): the
    ``sc identify --mechanism axis`` result as a plain dict."""

def effects() -> List[Dict[str, Any]]:
    """The catalogue of effects, as ``sc effects --json`` prints it; see
    :func:`slidercrank.effects`."""

def check_params(params: ParamsLike = None) -> ParamsDict:
    """Validate parameters and return them with every key; see :func:`slidercrank.check_params`."""

def read_trace(
    path: Union[str, "os.PathLike[str]"],
    counts_per_rev: Optional[float] = None,
    time_scale: float = 1.0,
) -> Dict[str, Any]:
    """Read a trace CSV as ``sc identify`` does: the present channels as numpy float64 arrays
    and ``notes`` (a list of str); :func:`slidercrank.read_trace` makes it a
    :class:`slidercrank.Trace`."""

def report_html(report: Union[Mapping[str, Any], str], figures: Optional[Figures] = None) -> str:
    """The one-page HTML report of a result: the page ``sc diagnose --html`` and ``sc identify
    --html`` write, from the dict :func:`slidercrank.diagnose`, :func:`slidercrank.diagnose_axis`
    or :func:`slidercrank.identify` returned (or its JSON text). Self-contained: inline CSS and
    SVG figures, one small script (the copy button of the parameters JSON), no external
    request; every text of the report is escaped.

    With ``figures`` (the curves the core returned beside the result) the page has every figure
    of the CLI's; without, the figures the JSON alone allows (for a diagnosis the gain ladder,
    for an axis also the binned residual against velocity), with a note. Raises ValueError for
    an object that is not such a result (or figures of another kind of result), TypeError for
    a value that JSON cannot hold."""
