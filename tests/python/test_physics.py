"""Physics checks from Python, with independent numpy transcriptions of the paper's formulas."""

import numpy as np
import pytest

import slidercrank as sc


def kinematics(params, theta):
    """Slider-crank kinematics (paper Eqs. 4-9): c, k, x2', y2', xB' at each angle."""
    r, l = params["mechanism"]["r"], params["mechanism"]["l"]
    s, co = np.sin(theta), np.cos(theta)
    c = np.sqrt(l**2 - r**2 * s**2)
    k = r * co / c
    dx2 = -r * s * (1 + k / 2)
    dy2 = r * co / 2
    dxb = -r * s * (1 + k)
    xb = r * co + c
    return k, dx2, dy2, dxb, xb


def inertia(params, theta):
    """M(theta) = jm + m1 r^2/2 + m2 (x2'^2 + y2'^2 + l^2 k^2/12) + m3 xB'^2."""
    m = params["mechanism"]
    k, dx2, dy2, dxb, _ = kinematics(params, theta)
    return (
        params["motor"]["jm"]
        + m["m1"] * m["r"] ** 2 / 2
        + m["m2"] * (dx2**2 + dy2**2 + m["l"] ** 2 * k**2 / 12)
        + m["m3"] * dxb**2
    )


def energy(params, run):
    m = params["mechanism"]
    kinetic = 0.5 * inertia(params, run["theta"]) * run["omega"] ** 2
    potential = 0.5 * m["m2"] * params["g"] * m["r"] * np.sin(run["theta"])
    return kinetic + potential


@pytest.fixture
def lossless(paper):
    """No friction, no damping, no current: a conservative crank under gravity."""
    paper["load"]["f_b"] = 0.0
    paper["motor"]["bm"] = 0.0
    paper["motor"]["kt"] = 0.3  # irrelevant with iq = 0
    assert paper["g"] == 9.81
    return paper


def test_energy_is_conserved_without_losses(lossless):
    run = sc.simulate(lossless, input="const:0", omega0=20.0, method="adaptive", rtol=1e-11)
    e = energy(lossless, run)
    drift = np.max(np.abs(e - e[0])) / abs(e[0])
    assert drift < 1e-7, drift
    assert run["theta"][-1] > 2 * np.pi  # it went round several times
    assert run["stats"]["events"] == 0


def test_energy_drift_of_rk4_is_small_but_visible(lossless):
    run = sc.simulate(lossless, input="const:0", omega0=20.0)
    e = energy(lossless, run)
    drift = np.max(np.abs(e - e[0])) / abs(e[0])
    assert drift < 1e-5, drift


def test_damping_and_friction_dissipate(paper):
    paper["motor"]["kt"] = 0.3
    run = sc.simulate(paper, input="const:0", omega0=20.0, method="adaptive", rtol=1e-10)
    e = energy(paper, run)
    # Without drive, the mechanical energy never increases (to integration accuracy).
    assert np.all(np.diff(e) <= 1e-9 * abs(e[0]))
    assert e[-1] < 0.9 * e[0]


def test_slider_channels_match_the_kinematics(paper_run, paper):
    _, _, _, dxb, xb = kinematics(paper, paper_run["theta"])
    np.testing.assert_allclose(paper_run["x_b"], xb, rtol=0, atol=1e-14)
    np.testing.assert_allclose(paper_run["v_b"], dxb * paper_run["omega"], rtol=0, atol=1e-12)


def test_alpha_is_the_derivative_of_omega(paper_run):
    t, w, a = paper_run["t"], paper_run["omega"], paper_run["alpha"]
    central = (w[2:] - w[:-2]) / (t[2:] - t[:-2])
    scale = np.max(np.abs(a))
    assert np.max(np.abs(central - a[1:-1])) < 1e-3 * scale
