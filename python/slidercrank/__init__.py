"""slidercrank: model, simulate, identify and diagnose servo-driven slider-crank mechanisms.

The Python face of **sc**: the physics runs in Rust (the sc-core crate, compiled into
``slidercrank._slidercrank``); this package gives it Python signatures, documentation and
objects that fit together:

- :func:`simulate` returns a :class:`Trace` (numpy float64 channels and ``stats``), which
  :meth:`Trace.to_csv` writes and :func:`read_trace` reads back;
- :func:`identify` takes traces (a :class:`Trace`, a CSV path, a dict of arrays, or a list of
  them) and returns an :class:`IdentifyResult`, whose ``.parameters`` is a :class:`Params`;
- :func:`diagnose` takes the same traces and returns a :class:`DiagnoseReport`, whose
  ``.parameters`` is the extended model; :func:`diagnose_axis` diagnoses a direct-drive axis
  and returns an :class:`AxisDiagnoseReport`; :func:`simulate_closed_loop` runs an axis under
  its position controller and :func:`identify_axis` identifies it (IDIM-LS, or IDIM-IV and
  DIDIM through the closed loop) into an :class:`AxisIdentifyResult`;
- a :class:`Params` goes wherever ``params=`` goes, and every object is a mapping, so it goes
  wherever the plain dict went. :mod:`slidercrank.plot` draws them, :mod:`slidercrank.fleet`
  identifies many mechanisms at once.

>>> import slidercrank as sc
>>> run = sc.simulate()                      # the paper's Sec. 5.2 run
>>> round(float(run["theta"][-1]), 6)
29.382504
>>> fit = sc.identify(run, method="rls")     # the masses back from the trace
>>> sorted(fit.estimate)
['m1', 'm2', 'm3']
>>> sc.simulate(fit.parameters, t_end=0.5)  # the fitted model runs as it is
Trace(501 samples, 0..0.5 s, channels t, theta, omega, alpha, iq, x_b, v_b; stats)
"""

from slidercrank._api import (
    check_params,
    design_input,
    diagnose,
    diagnose_axis,
    effects,
    identify,
    identify_axis,
    paper_params,
    report_html,
    simulate,
    simulate_closed_loop,
)
from slidercrank._objects import (
    AxisDiagnoseReport,
    AxisIdentifyResult,
    DiagnoseReport,
    IdentifyResult,
    Params,
    Result,
    Trace,
    read_trace,
)
from slidercrank._slidercrank import SimulationError, __version__
from slidercrank._types import (
    FloatArray,
    Generation,
    IdentifyInput,
    IdentifyRms,
    ParamsDict,
    ParamsLike,
    SimulationResult,
    SimulationStats,
    TraceLike,
    TracesLike,
)

SimulationError.__doc__ = """A simulation that could not be completed.

A fixed RK4 step could not resolve the motion (an exploding run), the state became non-finite,
friction events chattered, the step budget ran out, or the adaptive step size underflowed.
Invalid arguments raise ValueError instead. A subclass of RuntimeError.

Examples
--------
>>> import slidercrank as sc
>>> try:
...     sc.simulate(input="const:1e9")           # a current that blows the state up
... except sc.SimulationError as e:
...     print("failed:", str(e).split(" at ")[0])
failed: fixed-step RK4 cannot resolve the motion
"""

__all__ = [
    "AxisDiagnoseReport",
    "AxisIdentifyResult",
    "DiagnoseReport",
    "FloatArray",
    "Generation",
    "IdentifyInput",
    "IdentifyResult",
    "IdentifyRms",
    "Params",
    "ParamsDict",
    "ParamsLike",
    "Result",
    "SimulationError",
    "SimulationResult",
    "SimulationStats",
    "Trace",
    "TraceLike",
    "TracesLike",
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
