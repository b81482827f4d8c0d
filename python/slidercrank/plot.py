"""Plotting helpers (matplotlib, optional): the paper's figures from sc's results.

Each function takes what :func:`slidercrank.simulate` (a :class:`slidercrank.Trace`),
:func:`slidercrank.read_trace`, :func:`slidercrank.identify` (an
:class:`slidercrank.IdentifyResult`) or :func:`slidercrank.diagnose` (a
:class:`slidercrank.DiagnoseReport`) returned, or the plain dicts with the same keys; draws on
a new figure (or on the ``ax``/``axes`` given) and returns the matplotlib ``Figure``. Nothing
here computes physics.

>>> import slidercrank as sc
>>> from slidercrank import plot
>>> run = sc.simulate(t_end=0.5)
>>> fig = plot.compare(run, [("adaptive", sc.simulate(t_end=0.5, method="adaptive"))])
>>> fig.savefig("compare.png")                                      # doctest: +SKIP
"""

from typing import Any, Mapping, Optional, Sequence, Tuple

import numpy as np

__all__ = ["compare", "design", "ga_history", "gain", "residual_vs_angle", "rga_vs_rls"]


def _pyplot() -> Any:
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "slidercrank.plot needs matplotlib: pip install matplotlib"
        ) from e
    return plt


def _need(obj: Mapping[str, Any], keys: Sequence[str], what: str) -> None:
    if not isinstance(obj, Mapping):
        raise TypeError(f"{what} must be a Trace, a result or a dict, not {type(obj).__name__}")
    missing = [k for k in keys if k not in obj]
    if missing:
        raise ValueError(f"{what} lacks {', '.join(missing)}")


def compare(
    measured: Mapping[str, Any],
    simulated: Sequence[Tuple[str, Mapping[str, Any]]] = (),
    axes: Optional[Sequence[Any]] = None,
) -> Any:
    """Measured against simulated theta and omega over time (the paper's Figs. 3-4).

    Parameters
    ----------
    measured : Trace or Mapping
        A trace with ``t`` (s), ``theta`` (rad) and optionally ``omega`` (rad/s): a
        :class:`slidercrank.Trace` or a dict of arrays.
    simulated : sequence of (str, Trace or Mapping), optional
        (label, trace) pairs drawn over it.
    axes : pair of matplotlib Axes, optional
        The axes to draw theta and omega on; None: a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on.

    Raises
    ------
    TypeError
        ``measured`` is not a mapping.
    ValueError
        A trace lacks ``t`` or ``theta`` (or ``omega`` for a simulated one).

    Examples
    --------
    >>> import slidercrank as sc
    >>> from slidercrank import plot
    >>> run = sc.simulate(t_end=0.5)
    >>> fig = plot.compare(run, [("adaptive", sc.simulate(t_end=0.5, method="adaptive"))])
    >>> [len(ax.lines) for ax in fig.axes]
    [2, 2]
    """
    _need(measured, ["t", "theta"], "measured")
    plt = _pyplot()
    if axes is None:
        fig, axes = plt.subplots(2, 1, sharex=True, figsize=(9, 6))
    else:
        fig = axes[0].figure
    for ax, key, unit in zip(axes, ("theta", "omega"), ("rad", "rad/s")):
        if key in measured and measured[key] is not None:
            ax.plot(measured["t"], measured[key], color="0.2", lw=1.0, label="measured")
        for label, tr in simulated:
            _need(tr, ["t", key], f"simulated {label!r}")
            ax.plot(tr["t"], tr[key], lw=1.2, label=label)
        ax.set_ylabel(f"{key} ({unit})")
        ax.legend(loc="best")
    axes[-1].set_xlabel("t (s)")
    return fig


def residual_vs_angle(report: Mapping[str, Any], ax: Optional[Any] = None) -> Any:
    """A diagnosis's held-out equation error, mean per crank-angle bin, before and after
    extending the model: a position-dependent effect (ripple, imbalance) shows at a glance.

    Parameters
    ----------
    report : DiagnoseReport or Mapping
        A :func:`slidercrank.diagnose` result (or its JSON, read back).
    ax : matplotlib Axes, optional
        The axes to draw on; None: a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on: mean equation error (N m) against crank angle (rad, mod 2 pi).

    Raises
    ------
    ValueError
        ``report`` lacks ``baseline`` or ``extended``.

    Examples
    --------
    >>> import slidercrank as sc
    >>> from slidercrank import plot
    >>> fx = {"torque_ripple": {"a": 0.02, "k": 2, "psi": 0.0}}
    >>> run = sc.simulate(effects=fx, t_end=2, dt=0.02, noise_omega=0.01, seed=1)
    >>> fig = plot.residual_vs_angle(sc.diagnose(run, effects=["torque_ripple"], refine=False))
    >>> fig.axes[0].get_xlabel()
    'crank angle (rad, mod 2 pi)'
    """
    _need(report, ["baseline", "extended"], "report")
    plt = _pyplot()
    fig, ax = (plt.subplots(figsize=(8, 4)) if ax is None else (ax.figure, ax))
    for key, label in (("baseline", "baseline"), ("extended", "extended")):
        bins = [
            b
            for b in report[key]["residual_tests"]["structure"]
            if b["against"].startswith("crank_angle")
        ]
        if bins:
            b = bins[0]
            mean = np.array([np.nan if v is None else v for v in b["mean"]], dtype=float)
            ax.plot(b["centres"], mean, marker="o", label=f"{label} (eta^2 = {b['eta2']:.2f})")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("crank angle (rad, mod 2 pi)")
    ax.set_ylabel("mean equation error (N m)")
    ax.set_title("held-out residual against crank angle")
    ax.legend(loc="best")
    return fig


def gain(report: Mapping[str, Any], ax: Optional[Any] = None) -> Any:
    """Every candidate effect's held-out delta BIC against the baseline (negative pays), with
    the selection threshold.

    Parameters
    ----------
    report : DiagnoseReport or Mapping
        A :func:`slidercrank.diagnose` result (or its JSON, read back).
    ax : matplotlib Axes, optional
        The axes to draw on; None: a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on: one bar per candidate, the effects found in green.

    Raises
    ------
    ValueError
        ``report`` lacks ``candidates`` or ``criterion``.

    Examples
    --------
    >>> import slidercrank as sc
    >>> from slidercrank import plot
    >>> run = sc.simulate(effects={"crank_viscous_damping": {"c_d": 3e-4}}, t_end=2, dt=0.02)
    >>> fx = ["crank_viscous_damping", "torque_ripple"]
    >>> r = sc.diagnose(run, effects=fx, refine=False)
    >>> fig = plot.gain(r)
    >>> len(fig.axes[0].patches) == len([c for c in r.candidates if c["delta_bic"] is not None])
    True
    """
    _need(report, ["candidates", "criterion"], "report")
    plt = _pyplot()
    cands = [c for c in report["candidates"] if c.get("delta_bic") is not None]
    labels = [c["effect"] + (f" ({c['variant']})" if c.get("variant") else "") for c in cands]
    values = np.array([c["delta_bic"] for c in cands], dtype=float)
    fig, ax = (
        plt.subplots(figsize=(8, 0.3 * max(len(cands), 4) + 1)) if ax is None else (ax.figure, ax)
    )
    shown = np.sign(values) * np.log10(1.0 + np.abs(values))
    found = {
        f["effect"] for f in report.get("findings", []) + report.get("partial_findings", [])
    }
    colors = ["tab:green" if c["effect"] in found else "0.6" for c in cands]
    ax.barh(range(len(cands)), shown, color=colors)
    ax.set_yticks(range(len(cands)))
    ax.set_yticklabels(labels)
    ax.invert_yaxis()
    t = report["criterion"]["threshold"]
    ax.axvline(np.sign(t) * np.log10(1.0 + abs(t)), color="k", ls="--", lw=1.0)
    ax.set_xlabel("held-out delta BIC, drawn as sign(x) log10(1 + |x|); negative pays")
    return fig


def design(designed: Mapping[str, Any], axes: Optional[Sequence[Any]] = None) -> Any:
    """A designed experiment (:func:`slidercrank.design_input`): the current to command, and
    each rival's predicted theta and omega under it, with their differences from the first.

    Parameters
    ----------
    designed : Mapping
        What :func:`slidercrank.design_input` returned (``t``, ``iq``, ``predictions``,
        ``summary``).
    axes : three matplotlib Axes, optional
        The axes for iq, theta and omega; None: a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on: iq(t) held at each sample with the current limit, then per rival
        its theta and omega less the first rival's (the differences the data must show).

    Raises
    ------
    ValueError
        ``designed`` lacks ``t``, ``iq``, ``predictions`` or ``summary``.

    Examples
    --------
    >>> import slidercrank as sc
    >>> from slidercrank import plot
    >>> run = sc.simulate(effects={"crank_viscous_damping": {"c_d": 3.145e-4}}, t_end=4,
    ...                   dt=0.02, counts_per_rev=4096, noise_omega=0.01, seed=1, hold=True)
    >>> d = sc.design_input(sc.diagnose(run))
    >>> fig = plot.design(d)
    >>> len(fig.axes), len(fig.axes[1].lines) == len(d["predictions"]) - 1
    (3, True)
    """
    _need(designed, ["t", "iq", "predictions", "summary"], "designed")
    plt = _pyplot()
    if axes is None:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    else:
        fig = axes[0].figure
    t = np.asarray(designed["t"], dtype=float)
    iq = np.asarray(designed["iq"], dtype=float)
    summary = designed["summary"]
    axes[0].step(t, iq, where="post", color="k", lw=1.0)
    limit = summary["limits"]["max_current_a"]
    for y in (limit, -limit):
        axes[0].axhline(y, color="0.6", ls="--", lw=0.8)
    axes[0].set_ylabel("iq (A)")
    axes[0].set_title(f"designed input ({summary['chosen']}): {summary['input'][:60]}")
    preds = list(designed["predictions"].items())
    if preds:
        _, first = preds[0]
        for label, p in preds[1:]:
            for ax, key in ((axes[1], "theta"), (axes[2], "omega")):
                diff = np.asarray(p[key], dtype=float) - np.asarray(first[key], dtype=float)
                ax.plot(t[: len(diff)], diff, lw=1.0, label=f"{label} - {preds[0][0]}")
    axes[1].set_ylabel("theta difference (rad)")
    axes[2].set_ylabel("omega difference (rad/s)")
    axes[2].set_xlabel("t (s)")
    if len(preds) > 1:
        axes[1].legend(fontsize="small")
    return fig


def ga_history(fit: Mapping[str, Any], ax: Optional[Any] = None) -> Any:
    """Best and mean fitness per generation of a GA identification (the paper's Figs. 6, 8).

    Parameters
    ----------
    fit : IdentifyResult or Mapping
        A :func:`slidercrank.identify` result of method ``rga`` or ``rga-paper``.
    ax : matplotlib Axes, optional
        The axes to draw on; None: a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on: fitness D / sum E^2 (log scale) against generation.

    Raises
    ------
    ValueError
        ``fit`` has no GA history (another method).

    Examples
    --------
    >>> import slidercrank as sc
    >>> from slidercrank import plot
    >>> fit = sc.identify(sc.simulate(t_end=0.5), method="rga-paper", pop=20, gens=5)
    >>> fig = plot.ga_history(fit)
    >>> [line.get_label() for line in fig.axes[0].lines]
    ['best', 'mean']
    """
    _need(fit, ["history"], "fit")
    hist = fit["history"]
    if not hist or not isinstance(hist[0], Mapping):
        raise ValueError("fit has no GA history (method rga or rga-paper)")
    plt = _pyplot()
    fig, ax = (plt.subplots(figsize=(8, 4)) if ax is None else (ax.figure, ax))
    g = [h["generation"] for h in hist]
    ax.semilogy(g, [h["best_fitness"] for h in hist], label="best")
    ax.semilogy(g, [h["mean_fitness"] for h in hist], label="mean")
    ax.set_xlabel("generation")
    ax.set_ylabel("fitness D / sum E^2")
    ax.set_title(f"{fit.get('method', 'GA')}: fitness per generation")
    ax.legend(loc="best")
    return fig


def rga_vs_rls(
    rga: Mapping[str, Any], rls: Mapping[str, Any], axes: Optional[Sequence[Any]] = None
) -> Any:
    """RLS estimates per sample against the RGA's final estimates, one panel per estimated
    parameter (the paper's Fig. 10).

    Parameters
    ----------
    rga : IdentifyResult or Mapping
        A :func:`slidercrank.identify` result of method ``rga`` or ``rga-paper`` (any result
        with ``estimate`` works).
    rls : IdentifyResult or Mapping
        A :func:`slidercrank.identify` result of method ``rls``.
    axes : sequence of matplotlib Axes, optional
        One axes per RLS parameter; None: a new figure.

    Returns
    -------
    matplotlib.figure.Figure
        The figure drawn on: each parameter's RLS estimate (kg, or N m s/rad for c_d) against
        the sample index.

    Raises
    ------
    ValueError
        ``rls`` has no per-sample history (another method).

    Examples
    --------
    >>> import slidercrank as sc
    >>> from slidercrank import plot
    >>> run = sc.simulate(t_end=0.5)
    >>> fig = plot.rga_vs_rls(sc.identify(run), sc.identify(run, method="rls"))
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['m1', 'm2', 'm3']
    """
    _need(rga, ["estimate"], "rga")
    _need(rls, ["history", "history_genes"], "rls")
    names = list(rls["history_genes"])
    hist = np.asarray(rls["history"], dtype=float)
    if hist.ndim != 2 or hist.shape[1] != len(names):
        raise ValueError("rls has no per-sample history (method rls)")
    plt = _pyplot()
    if axes is None:
        fig, made = plt.subplots(len(names), 1, sharex=True, figsize=(8, 2.2 * len(names)))
        panels = list(np.atleast_1d(made))
    else:
        panels = list(axes)
        fig = panels[0].figure
    for ax, j, name in zip(panels, range(len(names)), names):
        ax.plot(hist[:, j], label="RLS")
        if name in rga["estimate"]:
            ax.axhline(rga["estimate"][name], color="tab:red", ls="--", label="RGA")
        ax.set_ylabel(name)
        ax.legend(loc="best")
    panels[-1].set_xlabel("sample")
    return fig
