"""Types of the values that :mod:`slidercrank` returns (plain dicts, typed for checkers)."""

import os
from typing import Any, Dict, TypedDict, Union

import numpy as np
import numpy.typing as npt

__all__ = ["FloatArray", "ParamsDict", "ParamsLike", "SimulationResult", "SimulationStats"]

FloatArray = npt.NDArray[np.float64]
"""A one-dimensional float64 array, one value per sample."""

ParamsDict = Dict[str, Any]
"""A parameter object with the JSON keys, e.g. ``paper_params()``::

    {"mechanism": {"m1": 0.232, "m2": 0.332, "m3": 0.600, "r": 0.030, "l": 0.217},
     "motor": {"kt": 0.5652, "jm": 6.7e-5, "bm": 1.43e-2},
     "load": {"f_b": 0.100, "f_e": 0.0},
     "g": 9.81}

plus the optional ``"kind"`` and ``"effects"`` keys.
"""

ParamsLike = Union[None, ParamsDict, str, os.PathLike]
"""What ``params=`` accepts: None (the paper's values), a dict, a JSON string or a path."""


class SimulationStats(TypedDict):
    """What the integrator did (``simulate(...)["stats"]``)."""

    steps: int
    """Accepted steps."""
    rejected: int
    """Rejected steps (adaptive only)."""
    evaluations: int
    """Right-hand side evaluations, including those of event location."""
    events: int
    """Mode switches (friction events: stop, stick, release, reversal)."""
    kinks: int
    """Located kinks (slider dead centres)."""
    breakpoints: int
    """Input discontinuities stepped onto exactly."""
    h_min: float
    """Smallest accepted step, s (events excluded)."""
    h_max: float
    """Largest accepted step, s."""


class SimulationResult(TypedDict):
    """The result of :func:`slidercrank.simulate`: the trace's channels and the statistics.

    Every array has one value per sample, at ``t = k dt`` for ``k = 0 .. floor(t_end/dt)``.
    The array keys and their order are those of the trace CSV that ``sc simulate`` writes.
    """

    t: FloatArray
    """Sample times, s."""
    theta: FloatArray
    """Crank angle, rad (unwrapped)."""
    omega: FloatArray
    """Crank speed, rad/s."""
    alpha: FloatArray
    """Crank acceleration, rad/s^2 (right-continuous at input steps and friction events)."""
    iq: FloatArray
    """q-axis current command, A (the value that applies from ``t`` on)."""
    x_b: FloatArray
    """Slider position, m."""
    v_b: FloatArray
    """Slider velocity, m/s."""
    stats: SimulationStats
    """Integrator statistics."""
