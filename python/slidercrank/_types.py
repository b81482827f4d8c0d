"""Types of what :mod:`slidercrank` takes and returns, for type checkers and editors.

The aliases (``ParamsLike``, ``TraceLike``, ``TracesLike``, ``FloatArray``, ``ParamsDict``)
name what an argument accepts; the ``TypedDict`` classes name the keys of the plain dicts that
the compiled core returns (a :class:`slidercrank.Trace` of :func:`slidercrank.simulate` has the
keys of :class:`SimulationResult`, an :class:`slidercrank.IdentifyResult` those of
:class:`IdentifyResultDict`, a :class:`slidercrank.DiagnoseReport` those of
:class:`DiagnoseReportDict`, an :class:`slidercrank.AxisDiagnoseReport` those of
:class:`AxisDiagnoseReportDict`).
"""

import os
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, TypedDict, Union

import numpy as np
import numpy.typing as npt

__all__ = [
    "AxisDiagnoseReportDict",
    "FloatArray",
    "Generation",
    "DiagnoseReportDict",
    "IdentifyInput",
    "IdentifyResultDict",
    "IdentifyRms",
    "ParamsDict",
    "ParamsLike",
    "SimulationResult",
    "SimulationStats",
    "AxisRecordLike",
    "AxisRecordsLike",
    "TraceLike",
    "TracesLike",
]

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

ParamsLike = Union[None, Mapping[str, Any], str, os.PathLike[str]]
"""What ``params=`` accepts: None (the paper's values), a dict or any mapping with the JSON keys
(a :class:`slidercrank.Params` too), a JSON string, or a path to a JSON file."""


class SimulationStats(TypedDict):
    """What the integrator did: ``simulate(...).stats`` (also ``simulate(...)["stats"]``).

    A plain dict with the int keys ``steps`` (accepted steps), ``rejected`` (rejected steps,
    adaptive only), ``evaluations`` (right-hand side evaluations, event location included),
    ``events`` (friction mode switches), ``kinks`` (located slider dead centres),
    ``breakpoints`` (input discontinuities stepped onto), and the float keys ``h_min`` and
    ``h_max`` (smallest and largest accepted step, s).

    Examples
    --------
    >>> import slidercrank as sc
    >>> stats = sc.simulate(t_end=0.1).stats
    >>> stats["steps"], stats["rejected"], round(stats["h_max"], 9)
    (100, 0, 0.001)
    """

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
    """The keys of a :func:`slidercrank.simulate` result (a :class:`slidercrank.Trace`), as
    ``dict(trace)`` or the compiled core's plain dict has them.

    Float64 arrays ``t`` (s), ``theta`` (rad), ``omega`` (rad/s), ``alpha`` (rad/s^2), ``iq``
    (A), ``x_b`` (m), ``v_b`` (m/s), one value per sample at ``t = k dt`` for
    ``k = 0 .. floor(t_end/dt)``, in the column order of the trace CSV that ``sc simulate``
    writes; and ``stats`` (:class:`SimulationStats`).

    Examples
    --------
    >>> import slidercrank as sc
    >>> list(dict(sc.simulate(t_end=0.01)))
    ['t', 'theta', 'omega', 'alpha', 'iq', 'x_b', 'v_b', 'stats']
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


TraceLike = Union[str, os.PathLike[str], Mapping[str, Any]]
"""One trace for :func:`slidercrank.identify` and :func:`slidercrank.diagnose`: a
:class:`slidercrank.Trace` (what :func:`slidercrank.simulate` and :func:`slidercrank.read_trace`
return), a trace CSV file (str or ``os.PathLike``), or a dict of one-dimensional arrays with
the keys ``t``, ``theta``, ``iq`` and optionally ``omega``, ``alpha``, ``x_b``, ``v_b``."""

TracesLike = Union[TraceLike, Sequence[TraceLike]]
"""What ``identify(traces=...)`` accepts: one trace or a list of traces, fitted together."""

AxisRecordLike = Union[str, os.PathLike[str], Mapping[str, Any]]
"""One axis record for :func:`slidercrank.diagnose_axis`: a CSV file (columns ``t``, ``q`` and
the drive ``u``, or ``force``/``torque``), or a dict of one-dimensional arrays with those keys
(other keys are kept as named columns, e.g. for ``known_force``)."""

AxisRecordsLike = Union[AxisRecordLike, Sequence[AxisRecordLike]]
"""One axis record or a list of them."""


class Generation(TypedDict):
    """One GA generation of ``identify(...).history`` (the paper's Figs. 6 and 8).

    A plain dict: ``generation`` (int, 0 = the initial population), ``best_fitness`` and
    ``mean_fitness`` (the best and mean fitness D / sum E_i^2) and ``best`` (the best
    individual's genes, named by ``history_genes``).

    Examples
    --------
    >>> import slidercrank as sc
    >>> fit = sc.identify(sc.simulate(t_end=0.5), method="rga-paper", pop=10, gens=2)
    >>> [g["generation"] for g in fit.history], fit.history_genes
    ([0, 1, 2], ['m1', 'm2', 'm3', 'r', 'l'])
    """

    generation: int
    """Generation number (0 = the initial population)."""
    best_fitness: float
    """Best fitness D / sum E_i^2."""
    mean_fitness: float
    """Mean fitness of the population."""
    best: List[float]
    """The best individual's genes, named by ``history_genes``."""


class IdentifyRms(TypedDict):
    """RMS errors of a fit: ``identify(...).rms``.

    A plain dict: ``equation`` (the RMS equation error of Eq. 36, N m), ``theta`` (RMS of
    measured minus re-simulated theta over all traces, rad) and ``omega`` (the same for omega
    over the traces that have it, rad/s).

    Examples
    --------
    >>> import slidercrank as sc
    >>> rms = sc.identify(sc.simulate(t_end=0.5), method="rls").rms
    >>> sorted(rms), rms["theta"] < 1e-6
    (['equation', 'omega', 'theta'], True)
    """

    equation: float
    """RMS equation error (Eq. 36), N m."""
    theta: float
    """RMS of measured minus re-simulated theta over all traces, rad."""
    omega: float
    """RMS of measured minus re-simulated omega over all traces with omega, rad/s."""


class IdentifyInput(TypedDict):
    """One trace of a fit: an item of ``identify(...).inputs``.

    A plain dict: ``file`` (the path as given, or ``trace`` / ``traces[i]`` for a
    :class:`slidercrank.Trace` or a dict of arrays), ``samples`` (the samples used, after the
    derivative estimation's trimming) and ``notes`` (what reading and preprocessing did).

    Examples
    --------
    >>> import slidercrank as sc
    >>> sc.identify(sc.simulate(t_end=0.5), method="rls").inputs
    [{'file': 'trace', 'samples': 501, 'notes': []}]
    """

    file: str
    """The path as given, or ``trace`` / ``traces[i]`` for a dict of arrays."""
    samples: int
    """Samples used (after trimming by the derivative estimation)."""
    notes: List[str]
    """What reading and preprocessing did."""


class _IdentifyOptionalKeys(TypedDict, total=False):
    refine: Dict[str, float]
    """Output-error refinement figures ``{cost_before, cost_after}`` (with ``refine=True``)."""
    slider: Dict[str, Any]
    """What the slider measurements x_b, v_b added: ``samples``, ``condition_without``,
    ``condition_with``, ``stderr_without`` (present when they were used)."""
    intersample: Dict[str, Any]
    """The reading of the current between samples: ``choice`` (``zoh``, ``foh`` or
    ``auto``, as asked), ``used`` (``zoh`` or ``foh``) and ``equation_sse`` (each fitted
    reading's equation-error sum of squares, N^2 m^2)."""
    derivative_sensitivity: Dict[str, Any]
    """The equation-error fit's derivative sensitivity (without refinement or slider data,
    when the trace was differentiated): ``half_windows`` (the Savitzky-Golay half-window
    used and one half as long again, samples) and ``shift`` (by name, how far each estimate
    moves with the longer window). ``stderr`` already includes each shift in quadrature."""
    replica_check: Dict[str, Any]
    """The replica check of the equation-error fit (same conditions): ``replicas`` (noise
    draws), and by name ``shift`` (mean replica estimate minus the uncorrected estimate: the
    estimator's bias there), ``spread`` (the replicas' standard deviation) and
    ``uncorrected`` (the estimate before the correction). ``estimate`` is ``uncorrected``
    minus ``shift``, and ``stderr`` is ``max(sqrt(se^2 + (shift/2)^2), spread)``."""


class IdentifyResultDict(_IdentifyOptionalKeys):
    """The keys of an identification (:class:`slidercrank.IdentifyResult` is a dict with them):
    the object that ``sc identify`` writes as JSON, with the same keys and values
    (docs/formats.md#identify-result-json). The compiled core returns this plain dict."""

    method: str
    """``rga``, ``rga-paper``, ``rls`` or ``varpro`` (``+refine`` when refined)."""
    parameters: ParamsDict
    """The full parameter object with the estimates written in (usable as ``params=``)."""
    estimate: Dict[str, float]
    """The free parameters' estimates by name (m1, m2, m3 in kg; r, l in m; c_d in N m s/rad)."""
    stderr: Dict[str, float]
    """Their standard errors: the larger of the Gauss-Newton and the block-sandwich figures
    (with the derivative sensitivity added in quadrature), or refinement's output-error
    figures (docs/formats.md#identify-result-json)."""
    correlation: Dict[str, Dict[str, float]]
    """Their correlations, by name pair."""
    condition_number: Optional[float]
    """Condition number of the relatively scaled problem (None where infinite)."""
    identifiability: Dict[str, Any]
    """Which estimates the data determine: ``verdict`` (by name, ``identified`` when the
    standard error is below 50 % of the estimate, else ``not_identifiable``) and, when some
    are not, ``free_direction`` (the combination of relative changes the data leave free, a
    unit vector by name), ``free_direction_rel_stderr`` and ``across_rel_stderr`` (the worst
    relative standard error of any combination across it)."""
    fitness: Optional[float]
    """D / sum E_i^2 (Eq. 37a); None where infinite (an exact fit). JSON has no inf or nan,
    so every non-finite number of the result is None, as in the CLI's file."""
    rms: IdentifyRms
    """RMS errors: equation, and theta/omega of re-simulating every trace."""
    history: Union[List[Generation], List[List[float]], None]
    """GA: one record per generation; RLS: the estimate after each sample; else None."""
    history_genes: List[str]
    """The genes of the GA history, in order (RLS: the estimated parameters)."""
    seed: Optional[int]
    """The GA seed (None for rls and varpro)."""
    elapsed_s: float
    """Wall time of the identification, s."""
    evaluations: int
    """Equation-error passes over the samples."""
    inputs: List[IdentifyInput]
    """Per trace: name, samples and notes."""
    warnings: List[str]
    """E.g. an estimate at its search bound, a poorly determined combination."""


class DiagnoseReportDict(TypedDict):
    """The keys of a diagnosis (:class:`slidercrank.DiagnoseReport` is a dict with them): the
    report that ``sc diagnose`` writes as JSON, with the same keys and values
    (docs/formats.md#diagnosis-report-json). Nested objects are plain dicts and lists with the
    documented keys; every non-finite number is None. The compiled core returns this plain
    dict."""

    mechanism: Literal["slider_crank"]
    """Always ``slider_crank`` (the axis report's is ``axis``; both share the keys
    ``mechanism``, ``verdict``, ``baseline``, ``findings``, ``extended``, ``residual`` and
    ``candidates``)."""
    free: List[str]
    """The baseline's free parameters (``m1``, ``m2``, ``m3`` by default)."""
    baseline: Dict[str, Any]
    """``parameters``, ``holdout`` {theta_rms, omega_rms, fit_percent}, ``residual_tests``."""
    findings: List[Dict[str, Any]]
    """One per selected effect: ``effect``, ``parameters``, ``stderr``, ``gain``,
    ``confounded_with``, ``ranked_by``, ``separation`` (the designed input that would tell
    the group apart), ``rivals`` (each confounded effect as fitted in its place)."""
    partial_findings: List[Dict[str, Any]]
    """Shaped like ``findings``: with the verdict ``unexplained_residual``, the effects the
    selection added (not named as causes; ``findings`` is then empty)."""
    extended: Dict[str, Any]
    """As ``baseline``, for the extended model (``parameters`` usable as ``params=``)."""
    verdict: Literal["effects_found", "no_significant_effect", "unexplained_residual"]
    """The verdict."""
    residual: Dict[str, Any]
    """What the extended model leaves: ``extended.residual_tests`` again, at the top level as
    in the axis report."""
    summary: str
    """The paragraph that ``sc diagnose`` prints."""
    candidates: List[Dict[str, Any]]
    """Every candidate's first-step score."""
    criterion: Dict[str, Any]
    """The selection criterion in words, with its thresholds."""
    data: List[Dict[str, Any]]
    """Each piece of data: name, role (estimation/holdout), samples, span, the current's
    reading between samples (``intersample``: ``zoh`` or ``foh``), notes."""
    notes: List[str]
    """Remarks."""
    encoder_zero: Optional[Dict[str, float]]
    """The crank-angle encoder's zero that every output-error model estimates:
    ``theta_offset_rad`` (what the encoder reads minus the mechanical angle; the extended
    model's ``parameters["theta_offset"]``) and ``stderr_rad``. None with ``refine=False``."""
    elapsed_s: float
    """Wall time, s."""


class _AxisIdentifyOptionalKeys(TypedDict, total=False):
    iterations: List[Dict[str, Any]]
    """``"idim-iv"`` and ``"didim"``: the iterations from the IDIM-LS start, each with its
    ``estimates`` (by column name) and ``rms_force`` (N)."""
    converged: bool
    """``"idim-iv"`` and ``"didim"``: whether the estimate stopped moving within the iteration
    limit."""
    closed_loop: List[Dict[str, Any]]
    """With a controller in ``params``: the estimate simulated in closed loop on each record
    (``file``, ``samples``, ``rms_position`` and ``max_position`` m, ``rms_force`` N, and for
    scale the measured force's ``force_rms`` N and the loop's own ``tracking_rms`` m)."""
    derivative_sensitivity: Dict[str, Any]
    """``"idim-ls"``: the fit repeated with the low-pass cutoff lowered 1.5 times
    (``cutoff_hz``, ``alternate_cutoff_hz``) and the ``shift`` of each estimate by column
    name, folded into ``stderr`` in quadrature (the bias of noise differentiated twice)."""
    notes: List[str]
    """What was noticed on the way (the readers' notes first); absent when there is none."""


class AxisIdentifyResultDict(_AxisIdentifyOptionalKeys):
    """The keys of an axis identification (:class:`slidercrank.AxisIdentifyResult` is a dict
    with them): the JSON object that ``sc identify --mechanism axis`` writes, with the same
    keys and values (docs/formats.md#axis-identify-result-json). Force figures are in N (N m
    for a rotary axis); every non-finite number is None. The compiled core returns this plain
    dict."""

    method: Literal["idim-ls", "idim-iv", "didim"]
    """The method."""
    parameters: Dict[str, Any]
    """The identified axis parameter object (docs/formats.md#axis-params-json)."""
    estimates: Dict[str, float]
    """Estimates by column name (``m`` kg, ``f_v`` N s/m, ``f_c`` N, ``f_0`` N, ...)."""
    stderr: Dict[str, float]
    """Standard errors by column name: IDIM-LS's corrected for the residual's autocorrelation
    and widened by its ``derivative_sensitivity``, IDIM-IV's and DIDIM's the cluster-robust
    sandwich over contiguous blocks."""
    stderr_white: Dict[str, float]
    """Classical standard errors (white residual), by column name."""
    rms_force: float
    """RMS force residual of the method, N (DIDIM: the simulated closed loop's)."""
    samples: int
    """Samples fitted (moving, after the preprocessing)."""
    rest_velocity: float
    """Samples slower than this, m/s, were left out (at rest)."""
    preprocessing: Dict[str, Any]
    """The preprocessing: ``order``, ``cutoff_hz``, ``sample_rate_hz``, ``decimate``,
    ``trim_s``, ``trimmed_samples_each_end``, ``samples_in``, ``samples_out``, ``filter``,
    ``derivative``, ``force_alignment``."""
    files: List[Dict[str, Any]]
    """The input records."""
    elapsed_s: float
    """Wall time, s."""


class _AxisDiagnoseOptionalKeys(TypedDict, total=False):
    derivative_sensitivity: Dict[str, Any]
    """The final model refitted with the low-pass cutoff lowered 1.5 times: ``cutoff_hz``,
    ``alternate_cutoff_hz`` and the ``shift`` of each estimate, folded into every rung's
    ``stderr`` in quadrature."""
    known_force: Dict[str, Any]
    """With ``known_force=``: ``column``, ``heldout_rms_force_with`` and
    ``heldout_rms_force_without`` (N), ``effects_without``, ``verdict_without``."""
    force_timing: Dict[str, Any]
    """Unless ``held_force=True`` or a known force: the force read as held over each sample,
    compared (``heldout_rms_force_as_recorded``, ``heldout_rms_force_held`` N, ``delta_bic``,
    ``held_pays``, ``effects_held``, ``verdict_held``; where ``held_pays``, the ``shift`` of
    each final estimate between the readings, folded into the final ``stderr``)."""
    closed_loop: Dict[str, Any]
    """With the records' controller (``params=`` or ``reference=`` with a ``"controller"``):
    ``controller``, ``added_drive``, ``methods`` (the final structure by ``idim-ls``,
    ``idim-iv`` and ``didim``, each with its held-out closed-loop errors), ``estimates_agree``,
    ``chosen`` and ``reason``."""


class AxisDiagnoseReportDict(_AxisDiagnoseOptionalKeys):
    """The keys of an axis diagnosis (:class:`slidercrank.AxisDiagnoseReport` is a dict with
    them): the report that ``sc diagnose --mechanism axis`` writes as JSON, with the same keys
    and values (docs/formats.md#axis-diagnosis-report-json). Force figures are in N (N m for a
    rotary axis); every non-finite number is None. The compiled core returns this plain
    dict."""

    mechanism: Literal["axis"]
    """Always ``axis``."""
    verdict: Literal["effects_found", "no_significant_effect", "unexplained_residual"]
    """The verdict."""
    summary: str
    """The paragraph that ``sc diagnose --mechanism axis`` prints."""
    baseline: Dict[str, Any]
    """The inertia-only model: ``parameters`` (an axis parameter object),
    ``heldout_rms_force`` N, ``heldout_rms_velocity`` m/s (None where not simulated)."""
    findings: List[Dict[str, Any]]
    """The final model's effects in the order added: ``effect``, ``parameters`` (params JSON
    keys), ``stderr`` (by coefficient name), ``gain`` {``heldout_rms_force_before``,
    ``heldout_rms_force_after``, ``delta_bic``, ``effective_samples``},
    ``confounded_with``, ``ranked_by``."""
    extended: Dict[str, Any]
    """As ``baseline``, for the final model."""
    effects: List[str]
    """The effects found, in the order added."""
    ladder: List[Dict[str, Any]]
    """The rungs, inertia only first."""
    parameters: Dict[str, Any]
    """The final model, an axis parameter object (usable as ``reference=``)."""
    candidates: List[Dict[str, Any]]
    """Every trial with its held-out delta BIC."""
    reference: Optional[Dict[str, Any]]
    """The reference model's structure fitted, against its values (None without
    ``reference=``)."""
    residual: Dict[str, Any]
    """What remains: RMS force errors, whiteness, the residual against velocity and the
    localisation test."""
    data: Dict[str, Any]
    """The records, what is held out, the preprocessing, the known-force column and the rest
    threshold."""
    notes: List[str]
    """Remarks."""
    elapsed_s: float
    """Wall time, s."""
