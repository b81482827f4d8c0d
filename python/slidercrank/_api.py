"""The functions of :mod:`slidercrank`: thin Python signatures and documentation over the
compiled core (``slidercrank._slidercrank``), which does all the work. Each converts the
core's plain result into the package's objects (:class:`Trace`, :class:`IdentifyResult`,
:class:`DiagnoseReport`) and passes every argument through unchanged."""

import os
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union, cast

import numpy.typing as npt

from slidercrank import _slidercrank as _core
from slidercrank._objects import (
    AxisDiagnoseReport,
    AxisIdentifyResult,
    DiagnoseReport,
    IdentifyResult,
    Result,
    Trace,
)
from slidercrank._types import AxisRecordsLike, ParamsDict, ParamsLike, TracesLike

__all__ = [
    "check_params",
    "design_input",
    "diagnose",
    "diagnose_axis",
    "effects",
    "identify",
    "identify_axis",
    "paper_params",
    "report_html",
    "simulate",
    "simulate_closed_loop",
]

#: What ``params=`` of the closed-loop functions accepts: an axis params dict, JSON text or a
#: path (docs/formats.md#axis-params-json).
AxisParamsLike = Union[str, "os.PathLike[str]", Mapping[str, Any]]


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
) -> Trace:
    """Simulate the servo-driven slider-crank and sample it every ``dt`` from 0 to ``t_end``.

    The paper's Eq. 35 with any catalogue effects, integrated by sc-core: the same computation
    as ``sc simulate``, bit for bit, with the same arguments (``--t-end`` is ``t_end``, and so
    on). The defaults are the paper's Sec. 5.2 run: the paper's parameters, iq = 0.4 A, 2 s at
    1 ms with RK4, from rest at theta = 0 (theta(2 s) = 29.38250370 rad). The simulation runs
    without holding the GIL, so other Python threads keep running.

    Parameters
    ----------
    params : None, dict, Params, str or os.PathLike, optional
        The parameters: None for the paper's values (:func:`paper_params`); a mapping with the
        JSON keys (``mechanism``, ``motor``, ``load``, ``g``, optional ``effects`` and
        ``kind``), e.g. a :class:`Params` or an identification's ``parameters``; the same
        object as JSON text; or the path of a JSON file (an ``sc identify`` result file works
        too). Unknown and missing keys are errors.
    input : str, Trace or dict, optional
        The current profile iq(t), A, as an ``sc --input`` spec: ``const:0.4``,
        ``step:t0=0.5,a0=0,a1=0.4``, ``steps:t=0;1.3,v=0.2;0.4``,
        ``sine:offset=0.3,amp=0.2,freq=1,phase=0``, ``square:amp=0.4,period=1``,
        ``chirp:amp=0.4,f0=0.2,f1=8``, ``multisine:amp=0.5,freqs=0.5;1;2``, or ``csv:FILE``
        (columns ``t`` and ``iq``; a trace CSV works). Or a :class:`Trace` (or a dict of
        arrays with ``t`` and ``iq``) in place of the trace CSV: its ``t`` and ``iq`` are the
        profile, read as ``csv:`` reads them (``iq[i]`` from ``t[i]`` on, 0 before ``t[0]``,
        the last value holds; the other channels are not used), so a measured trace's current
        is replayed, and ``simulate(p, input=tr)`` equals ``simulate(p, input="csv:run.csv")``
        after ``tr.to_csv("run.csv")``.
    t_end : float, optional
        End time, s (> 0).
    dt : float, optional
        Sample period, s (0 < dt <= t_end); also the RK4 step unless ``steps_per_sample`` > 1.
    method : {"rk4", "adaptive"}, optional
        The paper's fixed-step classical Runge-Kutta, or an adaptive Dormand-Prince 5(4) with
        error control, for reference runs.
    rtol : float, optional
        Relative tolerance per step of ``"adaptive"``, in (0, 1); ignored by ``"rk4"``.
    atol : float, optional
        Absolute tolerance per step of ``"adaptive"`` (> 0); default ``rtol * 1e-2``.
    steps_per_sample : int, optional
        RK4 steps per sample (>= 1); ignored by ``"adaptive"``.
    theta0 : float, optional
        Initial crank angle, rad.
    omega0 : float, optional
        Initial crank speed, rad/s.
    fb_reading : {"coulomb", "constant-push"}, optional
        How ``load.f_b`` is read: slider Coulomb friction ``F_B = -f_b sgn(v_B)`` (default),
        or the paper's literal constant force ``+f_b`` along +X (also spelt
        ``"constant_push"``; theta(2 s) = 29.5848 rad).
    counts_per_rev : int, optional
        Measurement: encoder counts per revolution; theta is rounded down to whole counts.
    noise_theta : float, optional
        Measurement: standard deviation of Gaussian noise added to theta, rad.
    noise_omega : float, optional
        Measurement: standard deviation of Gaussian noise added to omega, rad/s.
    drop : sequence of {"omega", "alpha", "slider"}, optional
        Measurement: channels left out of the result (``"slider"`` is x_b and v_b).
    seed : int, optional
        Seed of the measurement noise (the same seed gives the CLI's noise).
    effects : dict, optional
        Catalogue effects to add to (or replace in) ``params``, ``{identifier: {key: value}}``
        (see :func:`effects`), e.g. ``{"crank_viscous_damping": {"c_d": 3e-4}}`` (N m s/rad).
    noise : float or (float, float), optional
        Shorthand for the noise: theta's (rad), or the pair (theta rad, omega rad/s); not
        together with ``noise_theta``/``noise_omega``.
    hold : bool, optional
        Sample the input at ``dt`` and hold it (a digital drive's zero-order hold), as
        identify and diagnose read a trace's iq.

    Returns
    -------
    Trace
        The channels ``t`` (s), ``theta`` (rad), ``omega`` (rad/s), ``alpha`` (rad/s^2),
        ``iq`` (A), ``x_b`` (m), ``v_b`` (m/s), each of ``floor(t_end/dt) + 1`` samples (less
        those dropped), as writable float64 arrays, and ``stats`` (also ``trace["stats"]``):
        the integrator's ``steps``, ``rejected``, ``evaluations``, ``events``, ``kinks``,
        ``breakpoints`` and ``h_min``, ``h_max`` (s). Its keys are those of the dict this
        function used to return, so ``run["theta"]`` works as before.

    Raises
    ------
    ValueError
        Invalid parameters, input spec or option; the message names the field (``invalid
        parameter `mechanism.l` = 0.01: must be greater than r``). A trace as ``input``
        without ``t`` or ``iq``, or with values a ``csv:`` table refuses (non-finite,
        implausibly large, ``t`` not strictly increasing).
    TypeError
        An argument of the wrong type (``params=42``, ``t_end="2"``) or an unknown keyword.
    OSError
        A parameter file or ``csv:`` input file that cannot be read (``FileNotFoundError``
        when it does not exist).
    SimulationError
        The run failed numerically (non-finite state, chattering friction events, step size
        underflow).

    See Also
    --------
    identify : fit the parameters back from a trace.
    Trace.to_csv : write the trace CSV that ``sc identify`` reads.

    Examples
    --------
    >>> import slidercrank as sc
    >>> run = sc.simulate()                        # the paper's Sec. 5.2 run
    >>> round(float(run.theta[-1]), 6), len(run), run.stats["rejected"]
    (29.382504, 2001, 0)
    >>> p = sc.paper_params()
    >>> p["load"]["f_e"] = 0.5                     # a 0.5 N push on the slider
    >>> run = sc.simulate(p, input="step:t0=0.05,a1=0.4", t_end=0.1, method="adaptive")
    >>> len(run), run.stats["breakpoints"]
    (101, 1)
    >>> again = sc.simulate(p, input=run, t_end=0.1, method="adaptive")   # replay its iq
    >>> bool(abs(again.theta[-1] - run.theta[-1]) < 1e-9)
    True
    """
    d = cast(
        Dict[str, Any],
        _core.simulate(
            params,
            input,
            t_end,
            dt,
            method,
            rtol,
            atol,
            steps_per_sample,
            theta0,
            omega0,
            fb_reading,
            counts_per_rev,
            noise_theta,
            noise_omega,
            drop,
            seed,
            effects,
            noise,
            hold,
        ),
    )
    stats = d.pop("stats")
    return Trace._adopt(d, (), stats)


def identify(
    traces: TracesLike,
    params: ParamsLike = None,
    *,
    method: Literal["rga", "rga-paper", "rga_paper", "rls", "varpro"] = "varpro",
    free: Union[None, str, Sequence[str]] = None,
    with_damping: bool = False,
    bounds: Optional[Mapping[str, Tuple[float, float]]] = None,
    seed: Optional[int] = None,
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
    """Identify the slider-crank's unknown parameters from measured traces.

    Fits the paper's Eq. 35 to the samples by minimising the sum of squared equation errors
    (Eq. 36), i.e. maximising the fitness D / sum E_i^2 (Eq. 37a): the computation of
    ``sc identify`` with the same defaults and the same result, bit for bit (``elapsed_s``
    apart). By default the paper's Table 1 problem: m1, m2, m3, r and l free in the paper's
    domains, the motor, load and g known from ``params``. Reading, differentiation, the fit and
    the re-simulation run without holding the GIL; Ctrl-C stops a GA at the next generation.
    Options that do not apply to the method (``seed`` for ``"varpro"``, ...) are ignored with
    a ``UserWarning``, as the CLI warns.

    Parameters
    ----------
    traces : Trace, str, os.PathLike, dict, or a list of them
        One trace or a list of traces, fitted together with one set of parameters: a
        :class:`Trace` (a :func:`simulate` or :func:`read_trace` result), a trace CSV file
        (columns ``t``, ``theta``, ``iq``, optional ``omega``, ``alpha``, ``x_b``, ``v_b``;
        see :func:`read_trace`), or a dict of one-dimensional arrays with those keys. In-memory
        traces need finite values, strictly increasing ``t`` and at least 10 samples. A missing
        ``omega`` or ``alpha`` is estimated from ``theta`` by a Savitzky-Golay differentiator
        whose window is chosen from the noise; the half-window is trimmed from each end, and a
        note in ``inputs`` says so.
    params : None, dict, Params, str or os.PathLike, optional
        The known parameters, as for :func:`simulate` (None: the paper's): the motor, load, g
        and the values of the parameters that are not free (for ``"rls"``, r and l). An
        identification's ``parameters`` or result file works too.
    method : {"varpro", "rga", "rga-paper", "rls"}, optional
        ``"varpro"``: deterministic separable least squares (a grid over r, l with the masses
        solved exactly, then Levenberg-Marquardt). ``"rga"``: a GA over r and l with the
        masses solved exactly, then a polish (population 40, 30 generations). ``"rga-paper"``:
        the paper's Sec. 3.1 real-coded GA over all free parameters (population 200, 100
        generations), no polish. ``"rls"``: recursive least squares (Eqs. 45-47) for the
        masses (and c_d), r and l known.
    free : str or sequence of str, optional
        The free parameters among ``m1``, ``m2``, ``m3``, ``r``, ``l``, ``c_d`` (a list or a
        comma-separated str). Default ``m1,m2,m3,r,l`` (Table 1); ``m1,m2,m3`` for ``"rls"``.
    with_damping : bool, optional
        Free the crank damping c_d (Eq. 49, Table 2) as well.
    bounds : dict, optional
        Search domains ``{name: (lo, hi)}`` of free parameters: default m1, m2, m3 0-1 kg,
        r 0-0.1 m, l 0-1 m, c_d 0-0.001 N m s/rad. Bounds of a fixed parameter are ignored
        with a warning.
    seed : int, optional
        Seed of the GA (``"rga"``, ``"rga-paper"``); None is 0. A run is bit-identical for a
        seed, whatever the thread count.
    pop : int, optional
        GA population size (even); default 40, 200 for ``"rga-paper"``.
    gens : int, optional
        GA generations; default 30, 100 for ``"rga-paper"``.
    crossover : float, optional
        GA crossover probability p_c; default 1.
    mutation : float, optional
        GA mutation probability p_m per gene; default 0.08.
    d : float, optional
        The constant D of the fitness D / sum E_i^2; default 1.
    grid : int, optional
        Grid points per free geometry parameter, ``"varpro"`` only; default 10.
    p0 : float, optional
        Initial RLS covariance P(0) = p0 I, ``"rls"`` only; default 1e8.
    forgetting : float, optional
        RLS forgetting factor in (0, 1], ``"rls"`` only; default 1.
    counts_per_rev : float, optional
        The traces' theta is in raw encoder counts, this many per revolution (converted to
        rad; files and in-memory traces alike).
    refine : bool, optional
        Refine by output error (``sc identify --refine``): Levenberg-Marquardt on simulated
        versus measured theta and omega, from the equation-error estimate.
    slider : bool, optional
        Use the slider measurements ``x_b``, ``v_b`` when a trace has them, to pin the geometry
        (``slider=False`` is ``--no-slider``).
    intersample : {"auto", "zoh", "foh"}, optional
        How the logged iq behaves between samples: held (``"zoh"``, a drive logging its own
        set-point), linear (``"foh"``, a sampled continuous current), or both fitted and the
        one with the smaller equation error kept (``"auto"``).

    Returns
    -------
    IdentifyResult
        A dict with the keys of the ``sc identify`` JSON (docs/formats.md#identify-result-json)
        and typed attributes: ``method``, ``estimate``, ``stderr`` and ``correlation`` by
        parameter name (kg, m, N m s/rad), ``parameters`` (the full parameter object with the
        estimates written in; ``.parameters`` as a :class:`Params`), ``condition_number``,
        ``fitness``, ``rms`` (``equation`` N m, ``theta`` rad, ``omega`` rad/s),
        ``history``, ``history_genes``, ``seed``, ``elapsed_s`` (s), ``evaluations``,
        ``inputs``, ``warnings``, and ``refine``, ``slider``, ``intersample`` when those
        stages ran. Non-finite numbers are None, as in the JSON file.

    Raises
    ------
    ValueError
        An invalid method, option, free name, bound, parameter or trace (the message names it,
        with the file and line for a trace file).
    TypeError
        An argument of the wrong type.
    OSError
        A trace or parameter file that cannot be read (``FileNotFoundError`` when it does not
        exist).

    See Also
    --------
    diagnose : name the effects the baseline model misses.
    slidercrank.fleet.identify_many : many mechanisms in one call.

    Examples
    --------
    >>> import slidercrank as sc
    >>> run = sc.simulate(t_end=0.5)
    >>> fit = sc.identify(run, method="rls")            # the masses back, r and l known
    >>> {k: round(v, 6) for k, v in fit.estimate.items()}
    {'m1': 0.232, 'm2': 0.332, 'm3': 0.6}
    >>> fit = sc.identify(run, free=["m1", "m2", "m3", "r", "l"])   # varpro: the geometry too
    >>> round(fit.estimate["r"], 6), round(fit.estimate["l"], 6)
    (0.03, 0.217)
    >>> sc.simulate(fit.parameters, t_end=0.1).stats["steps"]      # the fit runs as it is
    100
    """
    result, figures = _core.identify(
        traces,
        params,
        method=method,
        free=free,
        with_damping=with_damping,
        bounds=bounds,
        seed=seed,
        pop=pop,
        gens=gens,
        crossover=crossover,
        mutation=mutation,
        d=d,
        grid=grid,
        p0=p0,
        forgetting=forgetting,
        counts_per_rev=counts_per_rev,
        refine=refine,
        slider=slider,
        intersample=intersample,
    )
    return IdentifyResult._with_figures(result, figures)


def diagnose(
    traces: TracesLike,
    params: ParamsLike = None,
    *,
    validate: Optional[TracesLike] = None,
    holdout: float = 0.3,
    effects: Union[None, str, Sequence[str]] = None,
    free: Union[None, str, Sequence[str]] = None,
    seed: int = 0,
    max_effects: int = 3,
    refine: bool = True,
    counts_per_rev: Optional[float] = None,
    intersample: str = "zoh",
) -> DiagnoseReport:
    """Diagnose the model against measured traces and name what it misses.

    Fits the baseline (the paper's Eq. 35 with the known motor and geometry), shows what it
    gets wrong on held-out data, names the cause from the catalogue of effects (forward
    selection by held-out delta BIC), extends the model and measures the gain: the computation
    of ``sc diagnose`` with the same defaults and the same report, bit for bit (``elapsed_s``
    apart). Runs without holding the GIL.

    Parameters
    ----------
    traces : Trace, str, os.PathLike, dict, or a list of them
        One trace or a list of traces, diagnosed together (as for :func:`identify`). ``iq`` is
        read as held between samples unless ``intersample="foh"``.
    params : None, dict, Params, str or os.PathLike, optional
        The known parameters (None: the paper's): motor, load, g, the geometry and the values
        of the parameters not free; effects given here are known, not searched.
    validate : Trace, str, os.PathLike, dict, or a list of them, optional
        Traces held out whole (the estimation traces are then used whole); None: each trace's
        last ``holdout`` fraction is held out.
    holdout : float, optional
        Fraction of each trace's duration held out at its end, in (0, 1).
    effects : str or sequence of str, optional
        Catalogue identifiers to try (a list or a comma-separated str); None or ``"all"``:
        every effect (see :func:`effects`).
    free : str or sequence of str, optional
        The baseline's free parameters (default ``m1, m2, m3``; the geometry known).
    seed : int, optional
        Seed of the baseline's GA.
    max_effects : int, optional
        Most effects forward selection adds (>= 1).
    refine : bool, optional
        Refine the baseline and the extended model by output error.
    counts_per_rev : float, optional
        The traces' theta is in raw encoder counts, this many per revolution.
    intersample : {"zoh", "foh", "auto"}, optional
        How ``iq`` behaves between samples in every simulation of the traces: ``"zoh"``,
        held from each sample to the next (a drive that logs its own set-point, and
        :func:`simulate` with ``hold=True``), or ``"foh"``, linear (a sampled continuous
        current, such as :func:`simulate`'s trace of a smooth profile without ``hold``), or
        ``"auto"`` (both run, and the one whose extended model has the smaller in-sample BIC
        on the estimation output error is kept, with a note; twice the time). Simulating a
        continuous current as held delays it by half a sample, a model error the diagnosis
        would report. Each ``data`` entry of the report says which was used.

    Returns
    -------
    DiagnoseReport
        A dict with the keys of the ``sc diagnose`` JSON (docs/formats.md#diagnosis-report-json)
        and typed attributes: ``verdict`` (``effects_found``, ``no_significant_effect`` or
        ``unexplained_residual``), ``findings`` (one per selected effect, with its parameters,
        standard errors and held-out gain), ``effects`` (their identifiers), ``baseline`` and
        ``extended`` (each model's parameters, held-out theta/omega RMS in rad and rad/s, and
        residual tests), ``summary``, ``candidates``, ``criterion``, ``data``, ``notes``,
        ``elapsed_s``; ``.parameters`` is the extended model as a :class:`Params`.

    Raises
    ------
    ValueError
        Bad parameters, an unknown effect, a holdout outside (0, 1), too few samples, or a
        malformed file (the message names the file and line).
    TypeError
        An argument of the wrong type.
    FileNotFoundError
        A trace file that does not exist.

    See Also
    --------
    identify : the fit alone.
    effects : the catalogue searched.

    Examples
    --------
    >>> import slidercrank as sc
    >>> truth = {"crank_viscous_damping": {"c_d": 3e-4}}        # hidden in the "measurement"
    >>> # 1 ms RK4 steps within the 20 ms samples: with one step per sample, RK4's own error
    >>> # in the noise-free theta (3e-4 rad) is structure a right model cannot follow
    >>> run = sc.simulate(effects=truth, t_end=2, dt=0.02, steps_per_sample=20,
    ...                   noise_omega=0.01, seed=1)
    >>> r = sc.diagnose(run, effects=["crank_viscous_damping", "torque_ripple"])
    >>> r.verdict, r.effects
    ('effects_found', ['crank_viscous_damping'])
    >>> abs(r.findings[0]["parameters"]["c_d"] - 3e-4) < 3e-5
    True
    """
    report, figures = _core.diagnose(
        traces,
        params,
        validate=validate,
        holdout=holdout,
        effects=effects,
        free=free,
        seed=seed,
        max_effects=max_effects,
        refine=refine,
        counts_per_rev=counts_per_rev,
        intersample=intersample,
    )
    return DiagnoseReport._with_figures(report, figures)


def design_input(
    report: Union[Mapping[str, Any], str],
    params: ParamsLike = None,
    *,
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
    """Design the next experiment: the input that tells a diagnosis's confounded effects apart.

    The computation of ``sc design-input`` with the same defaults. Each rival (a finding and
    the effects confounded with it, or the effects named in ``rivals``) is the report's
    extended model with that effect in the finding's place, as the diagnosis fitted it. For
    every ordered pair, one rival simulated as the truth and the other refitted to its data
    with the free masses, the misfit in the equation-error noise that the measurement would
    leave under the input (a replica measured like the diagnosed data) is the expected
    chi-square, and on the diagnosis's effective sample size an expected delta BIC. The
    design maximises the weakest pair's evidence, with D_s-optimality of the group's
    parameters as a second term: an offset plus sines on octave frequencies with their own
    amplitudes and phases (the ``sines:`` input spec), never above the current limit, held at
    each sample, searched by the genetic algorithm from the old menu's multisine and
    polished; runs above the speed limit are infeasible. The old fixed menu of profiles is
    scored the same way under the same limits and the better of the two proposed. Runs
    without holding the GIL.

    Parameters
    ----------
    report : Mapping or str
        A slider-crank diagnosis report (what :func:`diagnose` returned, or its JSON text).
    params : None, dict, Params, str or os.PathLike, optional
        The known model (geometry, masses, motor) in place of the report's extended model;
        the report's effects are kept.
    rivals : str or sequence of str, optional
        The rival effects (``"torque_ripple:2"`` for a ripple of order 2); None: the first
        finding with a confounded group, and that group. A rival the report has no fit for is
        only refitted, never simulated as the truth (a note says so).
    finding : int, optional
        The finding whose group to separate (0-based, findings then partial findings).
    max_current : float, optional
        The current limit, A; None: the largest |iq| of the diagnosed data.
    max_speed : float, optional
        The speed limit, rad/s; None: 1.5 times the fastest |omega| of the diagnosed data.
    duration : float, optional
        The experiment's duration, s; None: the diagnosed data's.
    dt : float, optional
        The sample period, s; None: the diagnosed data's.
    omega_measured : bool, optional
        Whether omega will be measured; None: as in the diagnosed data.
    seed : int, optional
        The search's seed (the same seed, the same design, for any thread count).
    population : int, optional
        The genetic algorithm's population (even, at least 4).
    generations : int, optional
        Its generations.
    max_force : float, optional
        An axis report (:func:`diagnose_axis`): the force limit, N (required there, as are
        ``rivals``, ``max_speed`` in m/s and ``stroke``). The design is then an open-loop
        force profile, returned as ``t`` and ``u`` (N), without ``predictions``.
    stroke : float, optional
        An axis report: the stroke (largest travel, max q - min q), m.

    Returns
    -------
    dict
        ``t`` and ``iq``: float64 arrays, the current to command at each sample (A), held to
        the next (the ``csv:`` table ``sc design-input --out`` writes); ``predictions``: each
        simulated rival's ``theta`` and ``omega`` under it (for :func:`slidercrank.plot.design`);
        ``summary``: the JSON ``sc design-input`` prints (``input``, the ``--input`` spec;
        ``chosen``, ``designed`` with its pairs and ``min_delta_bic``, ``menu``,
        ``best_menu``, ``gain_over_menu``, ``inseparable``, ``limits``, ``origin``, ...).

    Raises
    ------
    ValueError
        A report without a confounded group and no ``rivals``, an unknown rival, a limit out
        of range or a report that is not a slider-crank diagnosis (the message names it).
    TypeError
        An argument of the wrong type.

    See Also
    --------
    diagnose : the report it designs from.
    slidercrank.plot.design : the designed current and the rivals' predictions.

    Examples
    --------
    The paper's story: under a constant current a damping, a Coulomb torque and a
    torque-constant error explain the data equally well; the design tells them apart.

    >>> import slidercrank as sc
    >>> run = sc.simulate(effects={"crank_viscous_damping": {"c_d": 3.145e-4}}, t_end=4,
    ...                   dt=0.02, counts_per_rev=4096, noise_omega=0.01, seed=1, hold=True)
    >>> report = sc.diagnose(run)
    >>> report.findings[0]["confounded_with"]
    ['motor_coulomb_friction', 'torque_constant_error']
    >>> d = sc.design_input(report)
    >>> d["summary"]["chosen"], d["summary"]["input"].startswith("sines:")
    ('designed', True)
    >>> bool(abs(d["iq"]).max() <= d["summary"]["limits"]["max_current_a"])
    True
    >>> s = d["summary"]
    >>> bool(s["designed"]["min_delta_bic"] > s["gain_over_menu"] > 0)
    True
    """
    return _core.design_input(
        report,
        params,
        rivals=rivals,
        finding=finding,
        max_current=max_current,
        max_speed=max_speed,
        duration=duration,
        dt=dt,
        omega_measured=omega_measured,
        seed=seed,
        population=population,
        generations=generations,
        max_force=max_force,
        stroke=stroke,
    )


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
    params: Optional[AxisParamsLike] = None,
    added_drive: Optional[str] = None,
) -> AxisDiagnoseReport:
    """Diagnose a direct-drive axis (``u = m q_dd + effects``) on measured records.

    The computation of ``sc diagnose --mechanism axis`` with the same defaults and the same
    report (docs/formats.md#axis-diagnosis-report-json): IDIM-LS preprocessing, the ladder of
    models by held-out delta BIC of the force error with each rung's simulated velocity error,
    the reference model's structure against its values, and the localisation test of what
    remains. With the records' position controller (``params=``, or a ``reference`` that has
    a ``"controller"``) and their ``q_ref`` column, every rung is also judged in closed loop
    and the final structure is identified by IDIM-LS, IDIM-IV and DIDIM, one of them chosen
    (the report's ``closed_loop``), as ``sc diagnose --mechanism axis --params FILE`` does.
    Runs without holding the GIL.

    Parameters
    ----------
    records : str, os.PathLike, dict, or a list of them
        One record or a list: CSV paths (columns ``t`` s, ``q`` m and the drive ``u``, or
        ``force`` N / ``torque``, optional ``q_ref`` m), or dicts of arrays with those keys
        (other keys are kept as named columns, e.g. for ``known_force``).
    validate : str, os.PathLike, dict, or a list of them, optional
        Records to judge on (the benchmark's protocol); None: each record's last ``holdout``
        fraction.
    reference : dict, str or os.PathLike, optional
        An axis params dict, JSON text or path whose structure is fitted and compared value by
        value (``data/emps/emps_reference.json``).
    known_force : str, optional
        A record column added to the drive as a known force on the axis, N.
    holdout : float, optional
        Held-out fraction of each record without ``validate``, in (0, 0.9).
    effects : str or sequence of str, optional
        Axis effect identifiers to try (None or ``"all"``: the axis catalogue).
    max_effects : int, optional
        Most effects to add (>= 1).
    cutoff : float, optional
        The preprocessing's low-pass cutoff, Hz (None: min(100 Hz, 0.2 fs)).
    decimate : int, optional
        The preprocessing's decimation factor (None: to the cutoff's Nyquist rate).
    held_force : bool, optional
        The recorded force was held over each sample period (zero-order hold): align it with
        the acceleration before fitting. When False, the report's ``force_timing`` says whether
        the held reading would predict better.
    params : dict, str or os.PathLike, optional
        An axis params dict, JSON text or path whose ``"controller"`` is the records' position
        controller (``data/emps/emps_closed_loop.json``); None: the ``reference``'s controller,
        if any. Its other members are not used.
    added_drive : str, optional
        A record column added to the controller's output in closed loop, in its drive units
        (EMPS: ``pulses``, V); needs a controller.

    Returns
    -------
    AxisDiagnoseReport
        A dict with the keys of the ``sc diagnose --mechanism axis`` JSON
        (docs/formats.md#axis-diagnosis-report-json) and typed attributes: ``verdict``,
        ``effects`` (the identifiers selected, in the order added), ``ladder`` (each model from
        inertia only to the final one, with its held-out RMS force error in N and velocity
        error in m/s), ``parameters`` (the final axis model, usable as ``reference=``),
        ``candidates``, ``reference`` (the comparison with ``reference=``, else None),
        ``residual`` (what remains, with the localisation test), ``known_force``,
        ``force_timing``, ``data``, ``notes`` (the readers' notes first), ``summary``,
        ``elapsed_s``; with a controller also ``closed_loop`` (the three methods on the final
        structure, each with its closed-loop errors, and the ``chosen`` one: ``"idim-ls"``,
        ``"idim-iv"`` or ``"didim"``).

    Raises
    ------
    ValueError
        A malformed record (the message names the file, line and column), bad options, an
        unknown effect, too few samples, or ``added_drive`` without a controller.
    TypeError
        An argument of the wrong type.
    FileNotFoundError
        A record file that does not exist.
    SimulationError
        A closed-loop simulation failed (an unstable loop).

    See Also
    --------
    identify_axis : one structure identified, in open or closed loop.
    simulate_closed_loop : the axis under its controller.

    Examples
    --------
    >>> import numpy as np, slidercrank as sc
    >>> t = np.arange(4000) * 1e-3                           # 4 s at 1 kHz
    >>> q = 0.05 * np.sin(2 * np.pi * 0.5 * t)               # position, m
    >>> qdd = -(2 * np.pi * 0.5) ** 2 * q
    >>> qd = np.gradient(q, t)
    >>> u = 2.0 * qdd + 8.0 * qd                             # m = 2 kg, viscous 8 N s/m
    >>> r = sc.diagnose_axis({"t": t, "q": q, "force": u}, effects=["viscous_friction"])
    >>> r.effects, r["effects"] is r.effects
    (['viscous_friction'], True)
    >>> round(r.parameters["effects"]["viscous_friction"]["f_v"], 3)   # N s/m
    8.0

    In closed loop: the EMPS model under its controller, 1 um of noise on the position it
    reads, 4 s; the three methods are compared on the final structure and one is chosen:

    >>> axis = {"kind": "axis", "mechanism": {"m": 95.1},
    ...         "effects": {"viscous_friction": {"f_v": 203.5},
    ...                     "coulomb_friction": {"f_c": 20.4}, "offset_force": {"f_0": -3.2}},
    ...         "controller": {"kind": "pd", "kp": 160.18, "kv": 243.45, "gain": 35.15,
    ...                        "velocity_taps": 2}}
    >>> t = np.arange(4001) * 1e-3
    >>> run = sc.simulate_closed_loop(axis, 0.05 * (1 - np.cos(np.pi * t)),
    ...                               sensor_noise=1e-6, seed=1)
    >>> r = sc.diagnose_axis(run, params=axis)
    >>> r.effects, r["closed_loop"]["chosen"]
    (['viscous_friction', 'coulomb_friction', 'offset_force'], 'didim')
    """
    report, figures = _core.diagnose_axis(
        records,
        validate,
        reference,
        known_force,
        holdout,
        effects,
        max_effects,
        cutoff,
        decimate,
        held_force,
        params=params,
        added_drive=added_drive,
    )
    return AxisDiagnoseReport._with_figures(report, figures)


def simulate_closed_loop(
    params: AxisParamsLike,
    q_ref: "npt.ArrayLike",
    t: Optional["npt.ArrayLike"] = None,
    *,
    dt: float = 1e-3,
    q0: float = 0.0,
    qd0: float = 0.0,
    added_drive: Optional["npt.ArrayLike"] = None,
    sensor_noise: float = 0.0,
    seed: int = 0,
    steps_per_sample: int = 1,
) -> Dict[str, Any]:
    """Simulate a direct-drive axis in closed loop under its sampled position controller.

    The computation of ``sc simulate --params FILE`` for an axis params file with a
    ``"controller"`` (docs/formats.md#axis-params-json), the way the EMPS rig runs: at each
    sample ``t_k`` the controller reads the position (rounded to its ``position_quantum``, with
    ``sensor_noise``), computes the cascaded law ``u = gain kv (kp (q_ref - q) + ki integral -
    v)`` (``v`` a backward difference over ``velocity_taps`` samples, clipped to ``u_max``)
    and holds it until ``t_{k+1}``; between samples the axis moves under the held force, static
    friction included (RK4). Runs without holding the GIL.

    Parameters
    ----------
    params : dict, str or os.PathLike
        An axis params dict, JSON text or path with a ``"controller"``
        (``data/emps/emps_closed_loop.json``): the plant (``mechanism.m``, ``effects``) and
        the controller (``kind`` ``"pd"`` or ``"pid"``, ``kp`` 1/s, ``kv``, ``ki``, ``gain`` N
        per drive unit, ``velocity_taps``, ``u_max`` N, ``position_quantum`` m).
    q_ref : array_like
        The reference position at each sample, m (one-dimensional, at least two samples).
    t : array_like, optional
        The sample times, s: uniform (every step within 1 % of the mean), one per ``q_ref``
        value (a record's ``t``). None: ``k * dt``.
    dt : float, optional
        The sample period, s, when ``t`` is None (ignored otherwise).
    q0 : float, optional
        Initial position, m (to replay a record: its first ``q``).
    qd0 : float, optional
        Initial velocity, m/s (to replay a record as ``sc simulate --reference`` does: its
        first difference, ``(q[1] - q[0]) / (t[1] - t[0])``). The controller's positions
        before the first sample lie on the line through ``q0`` at this speed.
    added_drive : array_like, optional
        A known signal added to the controller's output at each sample, in its drive units
        (the force is ``gain`` times it; EMPS: the validation record's ``pulses``, V).
    sensor_noise : float, optional
        Standard deviation of Gaussian noise on the position the controller reads, m (>= 0);
        it enters the loop, as on a real rig.
    seed : int, optional
        Seed of the sensor noise.
    steps_per_sample : int, optional
        RK4 steps per sample period (>= 1).

    Returns
    -------
    dict
        Float64 arrays, one value per sample: ``t`` (s), ``q`` (the position as the
        controller read it, the record's "measured" q, m), ``q_true`` (the true position, m),
        ``qd`` (the true velocity, m/s), ``u`` (the drive force from each sample on, N,
        ``added_drive`` included), ``q_ref`` (m); and ``stats``, the integrator's counts (as
        :func:`simulate`'s). The dict is an axis record: :func:`identify_axis` and
        :func:`diagnose_axis` take it as it is.

    Raises
    ------
    ValueError
        Invalid parameters (the message names the field, ``controller.kp`` ...), params
        without a ``"controller"``, a ``t`` that is not uniform, arrays of different lengths,
        or a bad option (named).
    TypeError
        An argument of the wrong type (the message names it).
    FileNotFoundError
        A params file that does not exist.
    SimulationError
        The run failed numerically (an unstable loop).

    See Also
    --------
    identify_axis : the axis identified back from such a record (IDIM-IV, DIDIM).

    Examples
    --------
    A PD loop against a constant force ``f_0`` leaves the steady error
    ``f_0 / (gain kv kp)``:

    >>> import numpy as np, slidercrank as sc
    >>> axis = {"kind": "axis", "mechanism": {"m": 10.0},
    ...         "effects": {"viscous_friction": {"f_v": 40.0}, "offset_force": {"f_0": 6.0}},
    ...         "controller": {"kind": "pd", "kp": 20.0, "kv": 30.0, "gain": 2.0}}
    >>> q_ref = np.full(4001, 0.05)                   # hold 5 cm for 4 s at 1 kHz
    >>> run = sc.simulate_closed_loop(axis, q_ref)
    >>> list(run)
    ['t', 'q', 'q_true', 'qd', 'u', 'q_ref', 'stats']
    >>> round(float(q_ref[-1] - run["q"][-1]), 6), 6.0 / (2.0 * 30.0 * 20.0)
    (0.005, 0.005)
    """
    return _core.simulate_closed_loop(
        params,
        q_ref,
        t,
        dt=dt,
        q0=q0,
        qd0=qd0,
        added_drive=added_drive,
        sensor_noise=sensor_noise,
        seed=seed,
        steps_per_sample=steps_per_sample,
    )


def identify_axis(
    records: AxisRecordsLike,
    effects: Union[None, str, Sequence[str]] = None,
    *,
    method: Literal["idim-ls", "idim-iv", "didim"] = "idim-ls",
    params: Optional[AxisParamsLike] = None,
    added_drive: Optional[str] = None,
    cutoff: Optional[float] = None,
    decimate: Optional[int] = None,
    held_force: bool = False,
) -> AxisIdentifyResult:
    """Identify a direct-drive axis with a chosen set of effects, in open or closed loop.

    The computation of ``sc identify --mechanism axis`` with the same defaults and the same
    result (docs/formats.md#axis-identify-result-json): the IDIM-LS preprocessing of
    :func:`diagnose_axis` (zero-phase low-pass, central differences, decimation), then
    least squares on the inverse model (``"idim-ls"``, the EMPS benchmark's method), or,
    through the simulated closed loop, instrumental variables (``"idim-iv"``) or the
    closed-loop output error on the force (``"didim"``), from the IDIM-LS start. Those two need
    the records' controller (``params``) and reference (their ``q_ref``). Runs without holding
    the GIL.

    Parameters
    ----------
    records : str, os.PathLike, dict, or a list of them
        One record or a list, fitted jointly, as for :func:`diagnose_axis`: CSV paths or dicts
        of arrays with ``t`` (s), ``q`` (m), the drive ``u`` (or ``force``/``torque``, N) and,
        for the closed-loop methods, ``q_ref`` (m); a :func:`simulate_closed_loop` result is
        one.
    effects : str or sequence of str, optional
        Axis effect identifiers (a list or a comma-separated str) besides the mass; None: the
        benchmark's model ``viscous_friction, coulomb_friction, offset_force``.
    method : {"idim-ls", "idim-iv", "didim"}, optional
        The method.
    params : dict, str or os.PathLike, optional
        An axis params dict, JSON text or path whose ``"controller"`` is the records' position
        controller (``data/emps/emps_closed_loop.json``): needed by ``"idim-iv"`` and
        ``"didim"``; with it every method also reports its estimate simulated in closed loop on
        each record (``closed_loop``). Its other members are not used.
    added_drive : str, optional
        A record column added to the controller's output, in its drive units (EMPS:
        ``pulses``); needs ``params``.
    cutoff : float, optional
        The preprocessing's low-pass cutoff, Hz (None: min(100 Hz, 0.2 fs)).
    decimate : int, optional
        The preprocessing's decimation factor (None: to the cutoff's Nyquist rate).
    held_force : bool, optional
        The recorded force was held over each sample period (zero-order hold): align it with
        the acceleration before fitting.

    Returns
    -------
    AxisIdentifyResult
        The ``sc identify --mechanism axis`` JSON object as a dict with typed attributes
        (``fit.estimates`` is ``fit["estimates"]``): ``method``, ``parameters`` (the
        identified axis params, which :func:`simulate_closed_loop` takes once a
        ``"controller"`` is added), ``estimates``, ``stderr`` (IDIM-LS's corrected for the
        residual's autocorrelation and widened by its ``derivative_sensitivity``, the shift
        of each estimate when the fit is repeated with the cutoff lowered 1.5 times) and
        ``stderr_white`` by column name (``m`` kg, ``f_v`` N s/m, ``f_c`` N, ``f_0`` N, ...),
        ``rms_force`` (N), ``samples``, ``rest_velocity`` (m/s), ``preprocessing``,
        ``files``, ``elapsed_s``; for ``"idim-iv"`` and ``"didim"``
        ``iterations`` and ``converged``; with a controller ``closed_loop`` (per record:
        ``rms_position`` m, ``rms_force`` N, ...); ``notes`` when there are any (the readers'
        notes first).

    Raises
    ------
    ValueError
        An unknown method or effect, a closed-loop method without a controller in ``params``
        (the message names ``controller``), a malformed record (the message names the file,
        line and column), or too few samples.
    TypeError
        An argument of the wrong type.
    FileNotFoundError
        A record or params file that does not exist.
    SimulationError
        A closed-loop simulation failed (an unstable loop, or an iterate that is no valid axis
        model, such as a negative Coulomb friction).

    See Also
    --------
    diagnose_axis : which effects the records need, and the three methods compared.
    simulate_closed_loop : the axis under its controller.

    Examples
    --------
    Under a closed loop the force responds to the measurement noise, which biases least
    squares on the inverse model; DIDIM (or IDIM-IV) removes the bias. The EMPS model under
    its controller, 10 um of noise on the position it reads (a 2 s record):

    >>> import numpy as np, slidercrank as sc
    >>> axis = {"kind": "axis", "mechanism": {"m": 95.1},
    ...         "effects": {"viscous_friction": {"f_v": 203.5},
    ...                     "coulomb_friction": {"f_c": 20.4}, "offset_force": {"f_0": -3.2}},
    ...         "controller": {"kind": "pd", "kp": 160.18, "kv": 243.45, "gain": 35.15,
    ...                        "velocity_taps": 2}}
    >>> t = np.arange(2001) * 1e-3
    >>> run = sc.simulate_closed_loop(axis, 0.05 * (1 - np.cos(2 * np.pi * t)),
    ...                               sensor_noise=1e-5, seed=1)
    >>> ls = sc.identify_axis(run, params=axis)                   # IDIM-LS, the default
    >>> didim = sc.identify_axis(run, method="didim", params=axis)
    >>> round(ls["estimates"]["m"]), round(didim["estimates"]["m"]), didim["converged"]
    (76, 95, True)

    IDIM-LS's error bars say how far off it may be: the fit with the cutoff lowered moves the
    mass up by most of its bias, and that shift is in its standard error.

    >>> shift = ls.derivative_sensitivity["shift"]["m"]
    >>> round(shift), bool(95.1 - ls.estimates["m"] < 3 * ls.stderr["m"])
    (15, True)
    """
    return AxisIdentifyResult(
        _core.identify_axis(
            records,
            effects,
            method=method,
            params=params,
            added_drive=added_drive,
            cutoff=cutoff,
            decimate=decimate,
            held_force=held_force,
        )
    )


def effects() -> List[Dict[str, Any]]:
    """The catalogue of effects that :func:`diagnose` searches and ``effects=`` names.

    Returns
    -------
    list of dict
        As ``sc effects --json`` prints it, per effect: ``id`` (the key in
        ``params["effects"]``), ``term``, ``enters`` (``crank_torque``, ``slider_force`` or
        ``motor_torque``), ``params`` (each with ``key``, ``unit``, ``bounds``, ``linear``) and
        the regressor ``columns``.

    Examples
    --------
    >>> import slidercrank as sc
    >>> cat = sc.effects()
    >>> cat[0]["id"], [p["key"] for p in cat[0]["params"]], cat[0]["params"][0]["unit"]
    ('crank_viscous_damping', ['c_d'], 'N m s/rad')
    """
    return _core.effects()


def check_params(params: ParamsLike = None) -> ParamsDict:
    """Validate parameters as the CLI does and return them with every key.

    Parameters
    ----------
    params : None, dict, Params, str or os.PathLike, optional
        As ``params=`` of :func:`simulate`: None (the paper's), a mapping, JSON text, or the
        path of a JSON file.

    Returns
    -------
    dict
        The parameter object with every key (``kind``, ``mechanism``, ``motor``, ``load``,
        ``g``, and ``effects`` when present).

    Raises
    ------
    ValueError
        Invalid parameters; the message names the field.
    TypeError
        ``params`` of another type.
    FileNotFoundError
        A path that does not exist.

    See Also
    --------
    Params : the validated, immutable object.

    Examples
    --------
    >>> import slidercrank as sc
    >>> p = sc.paper_params()
    >>> p["mechanism"]["l"] = 0.01                  # shorter than the crank
    >>> sc.check_params(p)
    Traceback (most recent call last):
    ...
    ValueError: invalid parameter `mechanism.l` = 0.01: must be greater than r = 0.03 m (else the slider locks)
    """
    return _core.check_params(params)


def paper_params() -> ParamsDict:
    """The paper's parameters (Sec. 5.1) as a fresh, editable dict with the JSON keys.

    Returns
    -------
    dict
        ``{"kind": "slider_crank", "mechanism": {"m1": 0.232, "m2": 0.332, "m3": 0.6,
        "r": 0.03, "l": 0.217}, "motor": {"kt": 0.5652, "jm": 6.7e-05, "bm": 0.0143},
        "load": {"f_b": 0.1, "f_e": 0.0}, "g": 9.81}``: masses in kg, lengths in m, kt in
        N m/A, jm in kg m^2, bm in N m s/rad, forces in N, g in m/s^2. A new dict on every
        call: edit it and pass it as ``params=``.

    See Also
    --------
    Params.paper : the same as a validated, immutable object.

    Examples
    --------
    >>> import slidercrank as sc
    >>> p = sc.paper_params()
    >>> p["mechanism"]
    {'m1': 0.232, 'm2': 0.332, 'm3': 0.6, 'r': 0.03, 'l': 0.217}
    >>> p["mechanism"]["m3"] = 1.2                  # a heavier slider
    >>> float(sc.simulate(p, t_end=0.1).theta[-1]) < float(sc.simulate(t_end=0.1).theta[-1])
    True
    """
    return _core.paper_params()


def report_html(report: Union[Mapping[str, Any], str]) -> str:
    """The one-page HTML report of a result: the page ``sc diagnose --html`` and
    ``sc identify --html`` write.

    Self-contained: inline CSS and SVG figures, one small script (the copy button of the
    parameters JSON), no external request; every text of the report is escaped. Jupyter shows
    it for an :class:`IdentifyResult`, a :class:`DiagnoseReport` or an
    :class:`AxisDiagnoseReport` (``_repr_html_``).

    Parameters
    ----------
    report : Mapping or str
        What :func:`diagnose`, :func:`diagnose_axis` or :func:`identify` returned, or its JSON
        text (the ``--out`` file of the CLI).

    Returns
    -------
    str
        The HTML page. For a result that :func:`diagnose`, :func:`diagnose_axis` or
        :func:`identify` returned in this process, the page of the CLI's ``--html`` for the
        same inputs, every figure included: the records against the model (and the
        residuals), drawn from the curves of the run, which the result keeps beside its JSON.
        For a result without them (JSON text, a plain dict, :meth:`Result.from_json`, an
        unpickled result) the figures the JSON allows: for a diagnosis the gain ladder (and
        for an axis the binned residual against velocity), with a note saying so.

    Raises
    ------
    ValueError
        Not a diagnosis report or an identification result, or JSON text that does not parse.
    TypeError
        A value that JSON cannot hold.

    Examples
    --------
    >>> import slidercrank as sc
    >>> fit = sc.identify(sc.simulate(t_end=0.5), method="rls")
    >>> page = sc.report_html(fit)
    >>> page.startswith("<!DOCTYPE html>"), "</html>" in page
    (True, True)
    >>> "fig-identify_compare" in page                  # the trace against the estimate
    True
    >>> "fig-identify_compare" in sc.report_html(fit.to_json())   # JSON alone: no curves
    False
    """
    figures = report._figures if isinstance(report, Result) else None
    return _core.report_html(report, figures)
