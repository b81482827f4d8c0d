"""Type stubs of the compiled core ``slidercrank._slidercrank`` (built from crates/sc-py).

Import from :mod:`slidercrank`, which re-exports everything here.
"""

import os
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union

from slidercrank._types import (
    AxisRecordsLike,
    DiagnoseReport,
    IdentifyResult,
    ParamsDict,
    ParamsLike,
    SimulationResult,
    TracesLike,
)

__all__ = [
    "SimulationError",
    "_panic_for_test",
    "__version__",
    "check_params",
    "diagnose",
    "diagnose_axis",
    "effects",
    "identify",
    "paper_params",
    "read_trace",
    "report_html",
    "simulate",
]

__version__: str
"""The version of the compiled core (the workspace version of the Rust crates)."""

def _panic_for_test(message: str) -> None:
    """Panic inside Rust with ``message``: a test hook showing that a Rust panic in any call
    surfaces as a Python exception (``pyo3_runtime.PanicException``) and leaves the
    interpreter usable. Not part of the API."""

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
    counts_per_rev: Optional[int] = None,
    noise_theta: float = 0.0,
    noise_omega: float = 0.0,
    drop: Optional[Sequence[Literal["omega", "alpha", "slider"]]] = None,
    seed: int = 0,
    effects: Optional[Mapping[str, Mapping[str, float]]] = None,
    noise: Union[None, float, Tuple[float, float]] = None,
    hold: bool = False,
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
        counts_per_rev: Measurement: encoder counts per revolution; theta is rounded down to
            whole counts (``sc simulate --counts-per-rev``).
        noise_theta: Measurement: standard deviation of Gaussian noise added to theta, rad.
        noise_omega: Measurement: standard deviation of Gaussian noise added to omega, rad/s.
        drop: Measurement: channels not measured and left out of the result: ``"omega"``,
            ``"alpha"``, ``"slider"`` (x_b and v_b).
        seed: Seed of the measurement noise (the same seed gives the same noise as the CLI).
        effects: Catalogue effects to add to (or replace in) ``params``, ``{identifier: {key:
            value}}`` as in docs/formats.md#effect-catalogue (see :func:`effects`).
        noise: Shorthand for the measurement noise: a number (theta, rad) or a pair (theta
            rad, omega rad/s); not together with ``noise_theta``/``noise_omega``.
        hold: Sample the input at ``dt`` and hold it (a digital drive's zero-order hold), as
            ``identify`` and ``diagnose`` read a trace's iq (``sc simulate --hold``).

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

def identify(
    traces: TracesLike,
    params: ParamsLike = None,
    method: Literal["rga", "rga-paper", "rga_paper", "rls", "varpro"] = "varpro",
    free: Union[None, str, Sequence[str]] = None,
    with_damping: bool = False,
    bounds: Optional[Mapping[str, Tuple[float, float]]] = None,
    seed: int = 0,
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
) -> IdentifyResult:
    """Identify the unknown parameters of the slider-crank from measured traces: fit the
    paper's Eq. 35 to the samples by minimising the sum of squared equation errors (Eq. 36),
    i.e. maximising the fitness D / sum E_i^2 (Eq. 37a). The same computation as
    ``sc identify`` with the same defaults, and the same result: the dict is the JSON object
    that ``sc identify`` writes (only ``elapsed_s`` differs between runs).

    By default the paper's Table 1 problem: m1, m2, m3, r and l free in the paper's domains,
    everything else (motor Kt, Jm, Bm; load f_b, f_e; g) known from ``params``.

    >>> import slidercrank as sc
    >>> fit = sc.identify("data/paper_sec52.csv")                  # doctest: +SKIP
    >>> fit = sc.identify(sc.simulate(), method="rls")             # a simulate() result works
    >>> round(fit["estimate"]["m3"], 6)
    0.6

    Identification (file reading, derivative estimation, the fit and the re-simulation) runs
    without holding the GIL; a GA run stops with KeyboardInterrupt at the next generation.

    Args:
        traces: One trace or a list of traces, fitted together with one set of parameters.
            A trace is a CSV file (str or ``os.PathLike``; the format of ``sc identify``: columns
            ``t``, ``theta``, ``iq``, optional ``omega``, ``alpha``, ``x_b``, ``v_b``; comments,
            extra columns, wrapped angles are accepted as by the CLI), or a dict of
            one-dimensional arrays with those keys (a :func:`simulate` result works as it is;
            ``stats`` and other keys are ignored, with a note). Dict traces must have finite
            values, strictly increasing ``t`` and at least 10 samples. Where ``omega`` or
            ``alpha`` is missing, it is estimated from ``theta`` (``alpha`` from a measured
            ``omega``) with a Savitzky-Golay differentiator whose window is chosen from the
            noise; the half-window is trimmed from each end and a note in ``inputs`` says so.
        params: The known parameters, as for :func:`simulate` (None: the paper's Sec. 5.1
            values): the motor, load, g, and the values of the parameters that are not free
            (for ``"rls"``, the geometry r and l). An ``identify`` result's ``parameters`` or a
            result file works too.
        method: ``"varpro"`` (default): deterministic separable least squares (variable
            projection): a 10 x 10 grid over (r, l) with the masses (and c_d) solved exactly
            ranks starting points, and from its best local minima a Levenberg-Marquardt on
            the reduced problem in (r, l) converges. ``"rga"``: a GA over r and l only, the
            masses solved exactly in every evaluation, then a Levenberg-Marquardt polish
            (population 40, 30 generations). ``"rga-paper"``: the paper's Sec. 3.1 real-coded
            GA over all free parameters (population 200, 100 generations, p_c = 1,
            p_m = 0.08), no polish. ``"rls"``: recursive least squares (Eqs. 45-47) for the
            masses (and c_d), r and l known.
        free: The free parameters, of ``m1``, ``m2``, ``m3``, ``r``, ``l``, ``c_d``: a list or a
            comma-separated str. Default ``m1,m2,m3,r,l`` (Table 1), ``m1,m2,m3`` for ``"rls"``.
        with_damping: Free the crank damping c_d (Eq. 49, Table 2) as well.
        bounds: Search domains ``{name: (lo, hi)}`` of free parameters; the defaults are the
            paper's: m1, m2, m3 0-1 kg, r 0-0.1 m, l 0-1 m, c_d 0-0.001 N m s/rad. Bounds of a
            parameter that is not free are ignored with a warning.
        seed: Seed of the GA's random streams (``"rga"``, ``"rga-paper"``). A run is
            bit-identical for a seed, whatever the thread count.
        pop: GA population size (even); default 40, 200 for ``"rga-paper"``.
        gens: GA generations; default 30, 100 for ``"rga-paper"``.
        crossover: GA crossover probability p_c; default 1.
        mutation: GA mutation probability p_m per gene; default 0.08.
        d: The constant D of the fitness D / sum E_i^2; default 1.
        grid: Grid points per free geometry parameter, ``"varpro"`` only; default 10.
        p0: Initial RLS covariance P(0) = p0 I, ``"rls"`` only; default 1e8.
        forgetting: RLS forgetting factor in (0, 1], ``"rls"`` only; default 1.
        counts_per_rev: The traces' theta is in raw encoder counts, this many per revolution
            (converted to rad; files and dicts alike).
        refine: Refine by output error (``sc identify --refine``): Levenberg-Marquardt on
            simulated versus measured theta and omega from the equation-error estimate.
        slider: Use slider measurements (``x_b``, ``v_b``) when a trace has them, to pin the
            geometry (``sc identify`` does by default; ``slider=False`` is ``--no-slider``).
        intersample: How the logged iq behaves between samples (``--intersample``):
            ``"zoh"`` held from each sample to the next (a drive logging its own set-point),
            ``"foh"`` linear (a sampled continuous current), ``"auto"`` (default) both fitted,
            the one with the smaller equation error kept. It sets the current that matches a
            differentiated acceleration; the result's ``intersample`` says which was used.

    Options that do not apply to the method (``seed`` for ``"varpro"``, ...) are ignored with a
    ``UserWarning``, as the CLI warns.

    Returns:
        The result (:class:`IdentifyResult`): ``method``, ``parameters`` (the full parameter
        object with the estimates written in), ``estimate``, ``stderr`` and ``correlation`` by
        parameter name, ``condition_number``, ``fitness``, ``rms`` (``equation`` N m, and
        ``theta`` rad, ``omega`` rad/s of re-simulating every trace), ``history`` (GA: one
        record per generation; RLS: the estimate after each sample), ``history_genes``,
        ``seed``, ``elapsed_s``, ``evaluations``, ``inputs`` (per trace ``file``, ``samples``,
        ``notes``) and ``warnings``; ``refine`` and ``slider`` when those stages ran.
        Non-finite numbers are None, as in the JSON file.

    Raises:
        ValueError: An invalid method, option, free name, bound, parameter or trace (the
            message names it, with the file and line for a trace file).
        TypeError: An argument of the wrong type.
        OSError: A trace or parameter file cannot be read (``FileNotFoundError`` when it
            does not exist).
    """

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
) -> DiagnoseReport:
    """Diagnose the model against measured traces: fit the baseline (the paper's Eq. 35 with
    the known motor and geometry), show what it gets wrong on held-out data, name the cause
    from the catalogue of effects, extend the model and measure the gain. The same computation
    as ``sc diagnose`` with the same defaults, and the same report (docs/formats.md#diagnosis-report-json):
    the dict is the JSON object that ``sc diagnose`` writes (only ``elapsed_s`` differs).

    >>> import slidercrank as sc
    >>> r = sc.diagnose("data/paper_story.csv")                    # doctest: +SKIP
    >>> r["verdict"], r["findings"][0]["effect"]                    # doctest: +SKIP
    ('effects_found', 'crank_viscous_damping')

    Runs without holding the GIL.

    Args:
        traces: One trace or a list of traces (CSV paths or dicts of arrays, as for
            :func:`identify`), diagnosed together. ``iq`` is read as piecewise constant.
        params: The known parameters (None: the paper's): motor, load, g, the geometry, the
            values of parameters not free; effects given here are known, not searched.
        validate: Traces held out whole (the estimation traces are then used whole); None:
            each trace's last ``holdout`` fraction is held out.
        holdout: Fraction of each trace's duration held out at its end, in (0, 1).
        effects: Catalogue identifiers to try (a list or a comma-separated str); None or
            ``"all"``: every effect (see ``sc effects``).
        free: The baseline's free parameters (default ``m1, m2, m3``; the geometry known).
        seed: Seed of the baseline's GA.
        max_effects: Most effects forward selection adds (>= 1).
        refine: Refine the baseline and the extended model by output error (default True).
        counts_per_rev: The traces' theta is in raw encoder counts, this many per revolution.

    Raises:
        TypeError: An argument of the wrong type.
        ValueError: Bad parameters, an unknown effect, a holdout outside (0, 1), too few
            samples, or a malformed file (the message names the file and line).
        FileNotFoundError: A trace file that does not exist.
    """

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
) -> Dict[str, Any]:
    """Diagnose a direct-drive axis (``u = m q_dd + effects``) on measured records: the
    computation of ``sc diagnose --mechanism axis`` with the same defaults and the same report
    (docs/guide-cli.md#real-data-emps): IDIM-LS preprocessing, the ladder of models by held-out delta
    BIC of the force error with each rung's simulated velocity error, the reference model's
    structure against its values, and the localization test of what remains.

    >>> import slidercrank as sc
    >>> r = sc.diagnose_axis("data/emps/emps_estimation.csv",               # doctest: +SKIP
    ...                      validate="data/emps/emps_validation_pulses.csv",
    ...                      reference="data/emps/emps_reference.json")
    >>> r["effects"]                                                         # doctest: +SKIP
    ['viscous_friction', 'coulomb_friction', 'asymmetric_friction']

    Runs without holding the GIL.

    Args:
        records: One record or a list: CSV paths (columns t, q and u, or force/torque), or
            dicts of arrays with those keys (other keys are kept as named columns).
        validate: Records to judge on (the benchmark's protocol); None: each record's last
            ``holdout`` fraction.
        reference: An axis params dict, JSON string or path whose structure is fitted and
            compared value by value (``data/emps/emps_reference.json``).
        known_force: A record column added to the drive as a known force on the axis, N.
        holdout: Held-out fraction of each record without ``validate``, in (0, 0.9).
        effects: Axis effect identifiers to try (None or ``"all"``: the axis catalogue).
        max_effects: Most effects to add (>= 1).
        cutoff: The preprocessing's low-pass cutoff, Hz (None: min(100 Hz, 0.2 fs)).
        decimate: The preprocessing's decimation factor (None: to the cutoff's Nyquist).
        held_force: The recorded force was held over each sample period (zero-order hold):
            align it with the acceleration before fitting. When False, the report's
            ``force_timing`` says whether the held reading would predict better.

    Raises:
        TypeError: An argument of the wrong type.
        ValueError: A malformed record (the message names the file, line and column), bad
            options, an unknown effect, or too few samples.
        FileNotFoundError: A record file that does not exist.
    """

def effects() -> List[Dict[str, Any]]:
    """The catalogue of effects, as ``sc effects --json`` prints it: per effect its ``id``
    (the key in ``params["effects"]``), ``term``, ``enters`` (crank_torque, slider_force or
    motor_torque), ``params`` (``key``, ``unit``, ``bounds``, ``linear``) and regressor
    ``columns``."""

def check_params(params: ParamsLike = None) -> ParamsDict:
    """Validate parameters (None: the paper's; a dict, a JSON string or a file path) and return
    them as a dict with every key. Raises ValueError naming the field, as the CLI does."""

def read_trace(
    path: Union[str, "os.PathLike[str]"], counts_per_rev: Optional[float] = None
) -> Dict[str, Any]:
    """Read a trace CSV as ``sc identify`` does: the present channels as numpy float64 arrays
    and ``notes`` (a list of str). Use :func:`slidercrank.read_trace`, which returns a
    :class:`slidercrank.Trace`. Raises FileNotFoundError for a missing file and ValueError
    naming the line and column for a malformed one."""

def report_html(report: Union[Mapping[str, Any], str]) -> str:
    """The one-page HTML report of a result: the page ``sc diagnose --html`` and ``sc identify
    --html`` write, from the dict :func:`slidercrank.diagnose`, :func:`slidercrank.diagnose_axis`
    or :func:`slidercrank.identify` returned (or its JSON text). Self-contained: inline CSS and
    SVG figures, one small script (the copy button of the parameters JSON), no external
    request; every text of the report is escaped.

    The figures are those the result alone allows: for a diagnosis the gain ladder (and for an
    axis the binned residual against velocity); the figures of the records against the model
    need the run's curves, which only the CLI's ``--html`` has. Raises ValueError for an
    object that is not such a result, TypeError for a value that JSON cannot hold."""
