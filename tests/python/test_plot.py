"""slidercrank.plot: the figures draw from real results (matplotlib, Agg backend)."""

from pathlib import Path

import pytest

import slidercrank as sc

mpl = pytest.importorskip("matplotlib")
mpl.use("Agg")
from slidercrank import plot  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def _saved(fig, tmp_path, name):
    out = tmp_path / f"{name}.png"
    fig.savefig(out)
    assert out.stat().st_size > 1000
    mpl.pyplot.close(fig)


def test_compare_and_identification_figures(tmp_path):
    run = sc.simulate()
    fig = plot.compare(run, [("adaptive", sc.simulate(method="adaptive", rtol=1e-8))])
    assert len(fig.axes) == 2 and len(fig.axes[0].lines) == 2
    _saved(fig, tmp_path, "compare")
    rga = sc.identify(run, method="rga", seed=1)
    _saved(plot.ga_history(rga), tmp_path, "history")
    rls = sc.identify(run, method="rls")
    fig = plot.rga_vs_rls(rga, rls)
    assert len(fig.axes) == 3
    _saved(fig, tmp_path, "rga_vs_rls")


def test_diagnosis_figures(tmp_path):
    report = sc.diagnose(str(REPO / "data" / "paper_story.csv"))
    fig = plot.residual_vs_angle(report)
    assert len(fig.axes[0].lines) >= 2
    _saved(fig, tmp_path, "angle")
    fig = plot.gain(report)
    assert len(fig.axes[0].patches) == len([c for c in report["candidates"] if c["delta_bic"] is not None])
    _saved(fig, tmp_path, "gain")


def test_bad_input_is_an_exception():
    with pytest.raises(TypeError):
        plot.compare([1, 2, 3])
    with pytest.raises(ValueError, match="theta"):
        plot.compare({"t": [0, 1]})
    with pytest.raises(ValueError, match="GA history"):
        plot.ga_history(sc.identify(sc.simulate(), method="rls"))
