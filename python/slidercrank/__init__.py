"""slidercrank: model, simulate, identify and diagnose servo-driven slider-crank mechanisms.

The Python face of **sc**: the physics runs in Rust (the sc-core crate, compiled into
``slidercrank._slidercrank``); this package re-exports it with numpy arrays in and out.

>>> import slidercrank as sc
>>> run = sc.simulate()                      # the paper's Sec. 5.2 run
>>> round(float(run["theta"][-1]), 6)
29.382504
>>> p = sc.paper_params(); p["load"]["f_b"] = 0.0
>>> run = sc.simulate(p, input="step:t0=0.5,a1=0.4", method="adaptive", rtol=1e-9)
>>> fit = sc.identify(sc.simulate(), method="rls")   # the masses back from the trace
>>> sorted(fit["estimate"])
['m1', 'm2', 'm3']
>>> report = sc.diagnose("data/paper_story.csv")   # doctest: +SKIP
"""

import functools
from typing import Any, Callable

from slidercrank import _slidercrank as _core
from slidercrank._objects import Params, Result, Trace, read_trace
from slidercrank._slidercrank import (
    SimulationError,
    __version__,
    check_params,
    diagnose_axis,
    effects,
    paper_params,
    report_html,
    simulate,
)
from slidercrank._types import (
    DiagnoseReport,
    FloatArray,
    Generation,
    IdentifyInput,
    IdentifyResult,
    IdentifyRms,
    ParamsDict,
    ParamsLike,
    SimulationResult,
    SimulationStats,
    TraceLike,
    TracesLike,
)



def _returning_result(f: Callable[..., Any]) -> Callable[..., Result]:
    """``f`` with its dict result wrapped as a :class:`Result` (same keys and values)."""

    @functools.wraps(f)
    def call(*args: Any, **kwargs: Any) -> Result:
        return Result(f(*args, **kwargs))

    return call


identify = _returning_result(_core.identify)
diagnose = _returning_result(_core.diagnose)

__all__ = [
    "DiagnoseReport",
    "Params",
    "Result",
    "Trace",
    "check_params",
    "effects",
    "read_trace",
    "FloatArray",
    "Generation",
    "IdentifyInput",
    "IdentifyResult",
    "IdentifyRms",
    "ParamsDict",
    "ParamsLike",
    "SimulationError",
    "SimulationResult",
    "SimulationStats",
    "TraceLike",
    "TracesLike",
    "__version__",
    "diagnose",
    "diagnose_axis",
    "identify",
    "paper_params",
    "report_html",
    "simulate",
]
