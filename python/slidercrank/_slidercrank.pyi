"""Type stubs of the compiled core ``slidercrank._slidercrank`` (built from crates/sc-py).

Import from :mod:`slidercrank`, which re-exports everything here.
"""

from typing import Literal, Optional

from slidercrank._types import ParamsDict, ParamsLike, SimulationResult

__all__ = ["SimulationError", "__version__", "paper_params", "simulate"]

__version__: str
"""The version of the compiled core (the workspace version of the Rust crates)."""

class SimulationError(RuntimeError):
    """A simulation that could not be completed: the state became non-finite, friction events
    chattered, or the adaptive step size underflowed. Invalid arguments raise ValueError."""

def simulate(
    params: ParamsLike = None,
    input: str = "const:0.4",
    t_end: float = 2.0,
    dt: float = 0.001,
    method: Literal["rk4", "adaptive"] = "rk4",
    rtol: float = 1e-10,
    atol: Optional[float] = None,
    steps_per_sample: int = 1,
    theta0: float = 0.0,
    omega0: float = 0.0,
    fb_reading: Literal["coulomb", "constant-push", "constant_push"] = "coulomb",
) -> SimulationResult:
    """Simulate the servo-driven slider-crank (the paper's Eq. 35 with any effects) and sample
    it every ``dt`` seconds from 0 to ``t_end``. The same computation as ``sc simulate``.

    The defaults are the paper's Sec. 5.2 run: the paper's parameters, ``iq = 0.4 A``, 2 s at
    1 ms with RK4, from rest at ``theta = 0`` (``theta(2 s) = 29.38250370 rad``).

    The arguments are those of ``sc simulate`` (``--t-end`` is ``t_end``, and so on).
    The simulation runs without holding the GIL, so other Python threads keep running.

    Args:
        params: The parameters. ``None`` for the paper's values (:func:`paper_params`); a dict
            with the JSON keys (``{"mechanism": {...}, "motor": {...}, "load": {...}, "g": ...}``,
            optionally ``"effects"`` and ``"kind"``); the same object as a JSON string; or an
            ``os.PathLike`` naming a JSON file (an ``sc identify`` result file is accepted too).
            Unknown and missing keys are errors.
        input: The current profile iq(t), in amperes, as an ``sc --input`` spec: ``const:0.4``,
            ``step:t0=0.5,a0=0,a1=0.4``, ``steps:t=0;1.3,v=0.2;0.4``,
            ``sine:offset=0.3,amp=0.2,freq=1,phase=0``, ``square:amp=0.4,period=1``,
            ``chirp:amp=0.4,f0=0.2,f1=8`` (``T`` defaults to ``t_end``),
            ``multisine:amp=0.5,freqs=0.5;1;2``, or ``csv:FILE`` (columns ``t`` and ``iq``).
        t_end: End time, s (> 0).
        dt: Sample period, s (0 < dt <= t_end); also the RK4 step unless ``steps_per_sample``
            > 1.
        method: ``"rk4"``, the paper's fixed-step classical Runge-Kutta, or ``"adaptive"``, an
            adaptive Dormand-Prince 5(4) with error control, for reference runs.
        rtol: Relative tolerance per step of ``"adaptive"``, in (0, 1). Ignored by ``"rk4"``.
        atol: Absolute tolerance per step of ``"adaptive"`` (> 0); default ``rtol * 1e-2``.
            Ignored by ``"rk4"``.
        steps_per_sample: RK4 steps per sample (>= 1). Ignored by ``"adaptive"``.
        theta0: Initial crank angle, rad.
        omega0: Initial crank speed, rad/s.
        fb_reading: How ``load.f_b`` is read (``sc simulate --fb-reading``): ``"coulomb"``
            (slider Coulomb friction ``F_B = -f_b sgn(v_B)``, the default) or
            ``"constant-push"`` (also spelt ``"constant_push"``; the literal reading of the
            paper: a constant force ``+f_b`` along +X, giving ``theta(2 s) = 29.5848 rad``).

    Returns:
        A dict with one float64 array per channel, in the order of the trace CSV: ``t`` (s),
        ``theta`` (rad), ``omega`` (rad/s), ``alpha`` (rad/s^2), ``iq`` (A), ``x_b`` (m),
        ``v_b`` (m/s), each of length ``floor(t_end/dt) + 1``; and ``stats``, a dict of the
        integrator's statistics: ``steps``, ``rejected``, ``evaluations``, ``events``,
        ``kinks``, ``breakpoints`` (ints) and ``h_min``, ``h_max`` (s).

    Raises:
        ValueError: Invalid parameters, input spec or option; the message names the field
            (e.g. ``invalid parameter `mechanism.l` = 0.01: must be greater than r``).
        TypeError: An argument of the wrong type (e.g. ``params=42``, ``t_end="2"``).
        OSError: A parameter file or ``csv:`` input file cannot be read
            (``FileNotFoundError`` when it does not exist).
        SimulationError: The run failed numerically.
    """

def paper_params() -> ParamsDict:
    """The paper's parameters (Sec. 5.1) as a dict with the JSON keys::

        {"mechanism": {"m1": 0.232, "m2": 0.332, "m3": 0.6, "r": 0.03, "l": 0.217},
         "motor": {"kt": 0.5652, "jm": 6.7e-05, "bm": 0.0143},
         "load": {"f_b": 0.1, "f_e": 0.0},
         "g": 9.81}

    A fresh dict on every call: edit it and pass it as ``simulate(params=...)``.
    """
