#!/usr/bin/env python3
"""A physics-informed sparse-regression peer of `sc diagnose` (SINDy style, NumPy/SciPy only).

    python bench/peers/sparse_peer.py --params params.json --out DIR TRACE.csv [TRACE.csv ...]

writes DIR/<stem>.json per trace, in the schema the outside scorer reads (score_diagnose.py):
    {"verdict": "effects_found" | "no_significant_effect" | "unexplained_residual",
     "findings": [{"effect", "parameters": {json key: value}, "confounded_with": [ids]}],
     "elapsed_s", ...}
with sc's effect identifiers and JSON keys (docs/formats.md#effect-catalogue). It is what a competent user of
sparse regression would write for this problem, knowing the model (docs/physics.md#regressor), the
known parameters (--params: mechanism, motor Kt/Jm/Bm, load f_b/f_e, g) and the trace format
(iq is the drive's held command: "the value from t on"). It uses no truth of any test case.

Method
------
1. Derivatives: Savitzky-Golay (scipy.signal), polyorder 3. alpha is the deriv=1 filter of the
   measured omega when the CSV has omega, else the deriv=2 filter of theta. The window W (odd,
   samples) is the smallest with W dt >= 25 ms (and W >= 5) whose alpha noise, predicted from
   the signal's own white-noise level (a robust third-difference estimate) times the filter's
   noise gain, is at most 2 % of the RMS of alpha, capped at 81. 1 ms data get 25-81 samples
   by their noise; 20 ms data 5-19 (there the noise estimate is inflated by the signal
   itself, which costs bandwidth, not bias: F is on both sides).
2. The equation of motion, Eq. 35 in linear-in-parameters form (docs/physics.md#regressor,
   crates/sc-core/src/regressor.rs), residual R = X p - y = 0 with
       y = Kt iq - Jm alpha - Bm omega - f_b |xB'| sgn(omega) + f_e(load) xB'
   and the columns (parameter: column; the catalogue's signs)
       m1, m2, m3 : (dM/dm_k) alpha + (1/2)(dM'/dm_k) omega^2 + dV/dm_k      (always kept)
       c_d   : omega                      f_c  : |xB'| sgn(omega)
       c_s   : xB'^2 omega                tau_c: sgn(omega)
       f_e   : -xB'  (also the spring's preload k_s x0)
       mu_e cos psi : g cos(theta)        mu_e sin psi : -g sin(theta)
       A cos psi : -sin(k theta)          A sin psi : -cos(k theta)    (one k of 2..12: the one
                                          that cuts the baseline's held-out RMS most; k = 1 is
                                          the imbalance's span)
       eps   : -Kt iq                     t_c  : Kt d(iq)/dt  (first-order lag, tau ~ Kt iq - T_c Kt iq')
       k_s   : x_B xB'
   xB' = -r sin(theta) (1 + r cos(theta) / c), c = sqrt(l^2 - r^2 sin^2 theta), x_B = r cos + c.
   Both sides see the same filter: every term is passed through the one linear filter F that
   the alpha filter h applies to alpha (h . x = F[x''] for theta, F[x'] for omega; F is the
   equivalent smoothing kernel of h, sum 1, same window and polyorder). The terms with alpha
   go through h exactly (M alpha + M' omega^2 = d/dt (M omega), and M omega = d/dt G(theta),
   G the integral of M), the current's exactly (the held iq: iq[k] on [t_k, t_(k+1)); its steps
   as impulses for d(iq)/dt), and every other term by 4-point Gauss quadrature on the cubic
   interpolant of the measured motion (Hermite with the measured omega, else the interpolating
   spline of theta). (The literal recipe, the current and sign columns smoothed by the deriv=0
   Savitzky-Golay filter, is not the same filter: on noise-free simulated traces it leaves an
   equation error of 4e-3 to 3e-2 N m, against 1e-8 to 1e-3 for this.) Samples within W/2 + 1
   of the ends or of a sample with |omega| < 0.5 rad/s (where static friction, not the sliding
   law, holds) are dropped.
3. Fit: the first 70 % of the samples estimate, the last 30 % are held out. STLSQ on
   RMS-scaled columns (not centred: no intercept) over the whole library, thresholding whole
   effects (the imbalance and ripple pairs together, the spring by its stiffness column), never
   the masses: an effect is dropped while its torque contribution RMS is below 0.5 % of the
   RMS of y. Its ridge (1e-3 of the Gram diagonal, effects only) is needed: with eps, c_d and
   f_c all free every known scale of the equation (Kt, Bm, f_b; m1's column is Jm's) can be
   absorbed and the whole library has the trivial solution R = 0. The survivors are then
   selected by the threshold rule, on the held-out data:
       an effect is kept only if it cuts the held-out equation-error RMS by at least 2 % and
       the cut is significant: Diebold-Mariano t >= 2 of the squared-error difference
       (Newey-West variance, bandwidth W)
   (forward: add the survivor that cuts the held-out RMS most while it passes; then drop any
   that no longer passes on top of the others). A model whose signs are unphysical
   (c_d, f_c, c_s, tau_c, k_s, t_c < 0; eps <= -1) is not considered. These fits use a
   negligible ridge (1e-8). When the spring is kept, external_slider_force is not reported
   separately (its column is the spring's preload).
4. Confounding: another effect of the library whose columns have a canonical correlation
   >= 0.99 with a kept effect's columns, after the mass columns are projected out (estimation
   samples), is listed in that finding's confounded_with (an effect whose columns vanish on
   the data, e.g. the lag under a constant current, is alike to nothing).
5. Verdict: effects_found if anything is kept. Otherwise the baseline's residual (masses only)
   is tested against its own noise: taken every W samples (the filter makes neighbours
   correlated; W apart they are about independent under a correct model), a Ljung-Box test
   (lags up to 20) and a one-way F test of its mean over 24 crank-angle bins; if either rejects
   at p < 1e-3 the verdict is unexplained_residual, else no_significant_effect.
Parameters come from the final fit, in the catalogue's units: c_d, f_c, c_s, tau_c, f_e,
mu_e + psi (hypot / atan2 of the pair), a + k + psi, eps, t_c, k_s + x0 (= preload / k_s).
The rules and constants were fixed on traces simulated for the purpose (`sc simulate`, other
inputs and seeds than the sweep's), never on the sweep or its truth.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np

try:
    from scipy import stats
    from scipy.interpolate import CubicHermiteSpline, CubicSpline
    from scipy.signal import savgol_coeffs, savgol_filter
except ImportError:  # pragma: no cover
    sys.exit("sparse_peer.py needs SciPy: pip install scipy")

POLYORDER = 3
MIN_SPAN_S = 0.025  # shortest window span, s
ALPHA_NOISE_FRACTION = 0.02  # predicted alpha noise at most this fraction of RMS(alpha)
MAX_WINDOW = 81
MIN_WINDOW = 5
STUCK_OMEGA = 0.5  # rad/s
HOLDOUT = 0.3
RIDGE = 1e-8  # fits
RIDGE_SCREEN = 1e-3  # the STLSQ screen over the whole library
STLSQ_THRESHOLD = 0.005  # contribution RMS / RMS(y)
KEEP_GAIN = 0.02  # each kept effect must cut the held-out RMS by this fraction
DM_T = 2.0  # ... with a Diebold-Mariano t of at least this
ALIKE = 0.99
P_UNEXPLAINED = 1e-3
RIPPLE_K = range(2, 13)
NONNEG = {"crank_viscous_damping", "slider_coulomb_friction", "slider_viscous_friction",
          "motor_coulomb_friction", "slider_spring", "current_lag"}

# Catalogue order (sc effects).
CATALOGUE = ["crank_viscous_damping", "slider_coulomb_friction", "slider_viscous_friction",
             "motor_coulomb_friction", "external_slider_force", "crank_imbalance",
             "torque_ripple", "torque_constant_error", "current_lag", "slider_spring"]


# ---------------------------------------------------------------- input


def read_trace(path):
    """t, theta, omega (or None), iq from sc's trace CSV (header row; omega may be absent)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.genfromtxt(path, delimiter=",", skip_header=1, ndmin=2)
    col = {name.strip(): data[:, i] for i, name in enumerate(header)}
    omega = col.get("omega")
    if omega is not None and not np.all(np.isfinite(omega)):
        omega = None
    return col["t"], col["theta"], omega, col["iq"]


def read_params(path):
    with open(path) as f:
        p = json.load(f)
    p = p.get("parameters", p)
    return dict(m=p["mechanism"], motor=p["motor"], load=p["load"], g=p["g"],
                effects=p.get("effects") or {})


# ---------------------------------------------------------------- kinematics


def kinematics(theta, r, l):
    s, c_ = np.sin(theta), np.cos(theta)
    rs = r * s
    c = np.sqrt(l * l - rs * rs)
    k = r * c_ / c
    dk = -r * (l * l - r * r) * s / c ** 3
    return dict(
        sin=s, cos=c_, c=c, k=k, dk=dk,
        x_b=r * c_ + c,
        dx_b=-rs * (1.0 + k),
        d2x_b=-r * c_ * (1.0 + k) - rs * dk,
        dx_2=-rs * (1.0 + 0.5 * k), dy_2=0.5 * r * c_,
        d2x_2=-r * c_ * (1.0 + 0.5 * k) - 0.5 * rs * dk, d2y_2=-0.5 * rs,
    )


def mass_terms(kin, l, r, g):
    """Per-mass (inertia, half slope, gravity) of Eq. 35: disk, rod, slider."""
    rod = l * l / 12.0
    inertia = [np.full_like(kin["sin"], 0.5 * r * r),
               kin["dx_2"] ** 2 + kin["dy_2"] ** 2 + rod * kin["k"] ** 2,
               kin["dx_b"] ** 2]
    half = [np.zeros_like(kin["sin"]),
            kin["dx_2"] * kin["d2x_2"] + kin["dy_2"] * kin["d2y_2"] + rod * kin["k"] * kin["dk"],
            kin["dx_b"] * kin["d2x_b"]]
    grav = [np.zeros_like(kin["sin"]), g * kin["dy_2"], np.zeros_like(kin["sin"])]
    return inertia, half, grav


# ---------------------------------------------------------------- derivatives


def white_noise_sd(x):
    """Robust white-noise SD of a smooth signal: MAD of its third difference / sqrt(20)."""
    d3 = np.diff(x, 3)
    return 1.4826 * np.median(np.abs(d3 - np.median(d3))) / math.sqrt(20.0)


def savgol_gain(window, deriv, dt):
    """Noise gain (L2 norm of the centre kernel) of the Savitzky-Golay derivative filter."""
    h = savgol_coeffs(window, POLYORDER, deriv=deriv, delta=dt)
    return float(np.sqrt(np.sum(h * h)))


def choose_window(theta, omega, dt):
    lo = max(MIN_WINDOW, int(math.ceil(MIN_SPAN_S / dt)))
    lo += 1 - lo % 2
    if omega is not None:
        sig, deriv = omega, 1
    else:
        sig, deriv = theta, 2
    noise = white_noise_sd(sig)
    w = lo
    while True:
        alpha = savgol_filter(sig, w, POLYORDER, deriv=deriv, delta=dt)
        rms = float(np.sqrt(np.mean(alpha ** 2)))
        if noise * savgol_gain(w, deriv, dt) <= ALPHA_NOISE_FRACTION * rms or w + 2 > MAX_WINDOW:
            return w, noise
        w += 2


# ---------------------------------------------------------------- the one filter


def equivalent_kernel(window, deriv):
    """The smoothing kernel K that the Savitzky-Golay derivative filter h applies to the
    derivative: h . x = sum_m K_m avg_m(x^(deriv)), where avg_m is the mean over the sample
    interval [t_(m-1), t_m] (deriv 1) or the triangle-weighted mean around t_m (deriv 2), the
    exact means that first and second differences of samples take. Returns (offsets m, K);
    sum K = 1."""
    a = savgol_coeffs(window, POLYORDER, deriv=deriv, use="dot")  # delta = 1
    h = window // 2
    if deriv == 2:  # a_j = K_(j-1) - 2 K_j + K_(j+1)
        ms = np.arange(-h + 1, h)
        taps = ((-1, 1.0), (0, -2.0), (1, 1.0))
    else:  # a_j = K_j - K_(j+1)
        ms = np.arange(-h + 1, h + 1)
        taps = ((0, 1.0), (-1, -1.0))
    D = np.zeros((window, len(ms)))
    for c, m in enumerate(ms):
        for off, v in taps:
            D[m + off + h, c] += v
    K = np.linalg.lstsq(D, a, rcond=None)[0]
    return ms, K


GAUSS_X, GAUSS_W = np.polynomial.legendre.leggauss(4)
GAUSS_X = 0.5 * (GAUSS_X + 1.0)  # on [0, 1]
GAUSS_W = 0.5 * GAUSS_W


class Filter:
    """The one linear filter F that every term of the equation passes through.

    F is defined by the Savitzky-Golay derivative filter h that gives alpha (deriv 1 of the
    measured omega, or deriv 2 of theta): h . x = F[x^(deriv)]. Terms with alpha are taken
    exactly through h (M alpha + M' omega^2 = d/dt (M omega), and M omega = d/dt G(theta) with
    G = integral of M); every other term f(theta, omega) gets F[f] = K applied to its interval
    (or triangle) means, computed by 4-point Gauss quadrature on a cubic Hermite interpolant of
    the motion; the held current's means are exact (iq[k] on [t_k, t_(k+1))).
    """

    def __init__(self, t, theta, omega_meas, window):
        self.n, self.window = len(t), window
        self.dt = dt = float(np.median(np.diff(t)))
        self.deriv = 1 if omega_meas is not None else 2
        self.ms, self.K = equivalent_kernel(window, self.deriv)
        sg = lambda x, d=0: savgol_filter(x, window, POLYORDER, deriv=d, delta=dt)  # noqa: E731
        self.sg = sg
        # The motion between samples: the cubic Hermite interpolant of the measured theta and
        # omega, or the interpolating cubic spline of theta (not of a smoothed theta: the
        # smoothing's bias costs more than the noise the spline lets through, measured on
        # simulated traces). omega_s, the speed at the samples, decides where the crank is
        # near rest.
        if omega_meas is not None:
            spline = CubicHermiteSpline(t, theta, omega_meas)
            self.alpha = sg(omega_meas, 1)
            self.omega_s = omega_meas
        else:
            spline = CubicSpline(t, theta)
            self.alpha = sg(theta, 2)
            self.omega_s = sg(theta, 1)
        self.theta_s = theta
        tq = t[:-1, None] + GAUSS_X[None, :] * np.diff(t)[:, None]  # (n-1, 4)
        self.theta_q = spline(tq)
        self.omega_q = spline(tq, 1)
        self.theta_raw, self.omega_raw = theta, omega_meas

    def means(self, fq, f_at_samples):
        """Interval (deriv 1) or triangle (deriv 2) means of a term from its quadrature values
        fq (n-1, 4); the end samples take the term's sample value."""
        v = np.array(f_at_samples, dtype=float)
        if self.deriv == 1:
            v[1:] = fq @ GAUSS_W
        else:
            v[1:-1] = (fq[:-1] @ (GAUSS_W * GAUSS_X)) + (fq[1:] @ (GAUSS_W * (1.0 - GAUSS_X)))
        return v

    def apply_k(self, v):
        n = self.n
        out = np.zeros(n)
        idx = np.arange(n)
        for m, k in zip(self.ms, self.K):
            out += k * v[np.clip(idx + m, 0, n - 1)]
        return out

    def term(self, f):
        """F[f(theta, omega)] for a function of the motion."""
        fq = f(self.theta_q, self.omega_q)
        fs = f(self.theta_s, self.omega_s)
        return self.apply_k(self.means(fq, fs))

    def current(self, iq):
        """F[held iq] and F[d/dt held iq] (the steps as impulses, for the lag)."""
        dt = self.dt
        if self.deriv == 1:
            v = np.r_[iq[0], iq[:-1]]  # iq[m-1] holds on [t_(m-1), t_m)
            rate = np.r_[0.0, 0.0, np.diff(iq)[:-1]] / dt  # step at t_(m-1), inside the interval
        else:
            v = iq.copy()
            v[1:] = 0.5 * (iq[:-1] + iq[1:])  # triangle mean around t_m
            rate = np.r_[0.0, np.diff(iq)] / dt  # step at t_m, triangle peak
        return self.apply_k(v), self.apply_k(rate)

    def inertial(self, table):
        """F[I(theta) alpha + I'(theta) omega^2] = F[d/dt (I omega)], exactly, for a per-mass
        inertia I given by `table` (theta grid, I, G = its integral)."""
        if self.deriv == 1:
            I = np.interp(np.mod(self.theta_raw, 2 * np.pi), table[0], table[1])
            return self.sg(I * self.omega_raw, 1)
        return self.sg(g_of(table, self.theta_raw), 2)


def g_of(table, theta):
    """G(theta) = integral_0^theta I for a 2 pi-periodic I (table over one turn)."""
    grid, _, G = table
    q = np.floor(theta / (2 * np.pi))
    return q * G[-1] + np.interp(theta - 2 * np.pi * q, grid, G)


def inertia_tables(r, l, g):
    grid = np.linspace(0.0, 2 * np.pi, 20001)
    kin = kinematics(grid, r, l)
    inertia, _, _ = mass_terms(kin, l, r, g)
    out = []
    for I in inertia:
        G = np.concatenate([[0.0], np.cumsum(0.5 * (I[1:] + I[:-1]) * np.diff(grid))])
        out.append((grid, I, G))
    return out


# ---------------------------------------------------------------- the library


class Library:
    """Columns (name -> array), effect groups (effect -> column names), target y."""

    def __init__(self, t, theta, omega_meas, iq, P, ripple_ks=RIPPLE_K):
        n = len(t)
        dt = float(np.median(np.diff(t)))
        self.dt = dt
        w, noise = choose_window(theta, omega_meas, dt)
        self.window, self.noise = w, noise
        F = Filter(t, theta, omega_meas, w)
        m, mot, load, g = P["m"], P["motor"], P["load"], P["g"]
        r, l = m["r"], m["l"]
        kt = mot["kt"]
        tables = inertia_tables(r, l, g)

        def kin_term(fn):
            return F.term(lambda th, om: fn(kinematics(th, r, l), th, om))

        cols = {}
        for j, name in enumerate(["m1", "m2", "m3"]):
            # M alpha + (1/2) M' omega^2 + dV/dm = d/dt (M omega) - (1/2) M' omega^2 + dV/dm
            def rest(kin, th, om, j=j):
                _, half, grav = mass_terms(kin, l, r, g)
                return -half[j] * om * om + grav[j]
            cols[name] = F.inertial(tables[j]) + kin_term(rest)
        cols["c_d"] = F.term(lambda th, om: om)
        cols["f_c"] = kin_term(lambda k, th, om: np.abs(k["dx_b"]) * np.sign(om))
        cols["c_s"] = kin_term(lambda k, th, om: k["dx_b"] ** 2 * om)
        cols["tau_c"] = F.term(lambda th, om: np.sign(om))
        cols["f_e"] = kin_term(lambda k, th, om: -k["dx_b"])
        cols["mu_cos"] = F.term(lambda th, om: g * np.cos(th))
        cols["mu_sin"] = F.term(lambda th, om: -g * np.sin(th))
        for k in ripple_ks:
            cols[f"rs{k}"] = F.term(lambda th, om, k=k: -np.sin(k * th))
            cols[f"rc{k}"] = F.term(lambda th, om, k=k: -np.cos(k * th))
        fu, frate = F.current(iq)
        cols["eps"] = -kt * fu
        cols["t_c"] = kt * frate
        cols["k_s"] = kin_term(lambda k, th, om: k["x_b"] * k["dx_b"])
        y = (kt * fu - mot["jm"] * F.alpha - mot["bm"] * cols["c_d"]
             - load["f_b"] * cols["f_c"] - load["f_e"] * cols["f_e"])
        # Known effects (--params) are moved into y, not searched.
        self.known = set(P["effects"])
        y = y - self._known_torque(P["effects"], cols, F)
        # Samples used: away from the ends and from near-rest stretches.
        om = F.omega_s
        ok = np.ones(n, bool)
        h = w // 2
        ok[:h + 2] = False
        ok[n - h - 2:] = False
        for i in np.flatnonzero(np.abs(om) < STUCK_OMEGA):
            ok[max(0, i - h - 1):i + h + 2] = False
        self.mask = ok
        self.cols = cols
        self.y = y
        self.theta = F.theta_s
        self.n = n
        split = int(round((1.0 - HOLDOUT) * n))
        idx = np.arange(n)
        self.est = ok & (idx < split)
        self.held = ok & (idx >= split)
        self.base = ["m1", "m2", "m3"]
        self.groups = {
            "crank_viscous_damping": ["c_d"],
            "slider_coulomb_friction": ["f_c"],
            "slider_viscous_friction": ["c_s"],
            "motor_coulomb_friction": ["tau_c"],
            "external_slider_force": ["f_e"],
            "crank_imbalance": ["mu_cos", "mu_sin"],
            "torque_constant_error": ["eps"],
            "current_lag": ["t_c"],
            "slider_spring": ["k_s", "f_e"],
        }
        for e in list(self.groups):
            if e in self.known:
                del self.groups[e]
        self.ripple = {k: [f"rs{k}", f"rc{k}"] for k in ripple_ks}
        if "torque_ripple" in self.known:
            self.ripple = {}

    @staticmethod
    def _known_torque(fx, cols, F):
        """The columns times the values of effects given in --params (residual sign)."""
        tot = np.zeros(F.n)
        single = {"crank_viscous_damping": "c_d", "slider_coulomb_friction": "f_c",
                  "slider_viscous_friction": "c_s", "motor_coulomb_friction": "tau_c",
                  "external_slider_force": "f_e", "torque_constant_error": "eps",
                  "current_lag": "t_c"}
        for e, v in fx.items():
            if e in single:
                tot += cols[single[e]] * v[single[e]]
            elif e == "crank_imbalance":
                tot += v["mu_e"] * (cols["mu_cos"] * math.cos(v["psi"]) + cols["mu_sin"] * math.sin(v["psi"]))
            elif e == "torque_ripple":
                k = int(v["k"])
                tot += v["a"] * F.term(lambda th, om: -np.sin(k * th + v["psi"]))
            elif e == "slider_spring":
                tot += v["k_s"] * (cols["k_s"] + cols["f_e"] * v["x0"])
        return tot

    def matrix(self, names, rows):
        return np.column_stack([self.cols[c][rows] for c in names]) if names else np.zeros((rows.sum(), 0))


# ---------------------------------------------------------------- regression


def columns_of(groups, active):
    names = ["m1", "m2", "m3"]
    for e in active:
        for c in groups[e]:
            if c not in names:
                names.append(c)
    return names


def ridge_fit(X, y, ridge=RIDGE, n_free=3):
    """Least squares on RMS-scaled columns with a ridge of `ridge` times the Gram diagonal on
    every column but the first n_free (the masses); coefficients in the original units."""
    scale = np.sqrt(np.mean(X * X, axis=0))
    scale[scale == 0] = 1.0
    Xs = X / scale
    G = Xs.T @ Xs
    pen = np.full(G.shape[0], ridge * len(y))
    pen[:n_free] = 0.0
    xi = np.linalg.lstsq(G + np.diag(pen), Xs.T @ y, rcond=None)[0]
    return xi / scale


def fit(lib, groups, active, ridge=RIDGE):
    names = columns_of(groups, active)
    X = lib.matrix(names, lib.est)
    coef = ridge_fit(X, lib.y[lib.est], ridge)
    return names, dict(zip(names, coef))


def held_residual(lib, names, coef):
    X = lib.matrix(names, lib.held)
    return X @ np.array([coef[c] for c in names]) - lib.y[lib.held]


def held_rms(lib, names, coef):
    r = held_residual(lib, names, coef)
    return float(np.sqrt(np.mean(r * r)))


def pays(lib, without, with_):
    """Does the model `with_` (names, coef) beat `without` on the held-out data: its RMS
    lower by KEEP_GAIN and a Diebold-Mariano t of the squared-error difference >= DM_T
    (Newey-West variance, Bartlett weights, bandwidth the filter window)?"""
    r0, r1 = held_residual(lib, *without), held_residual(lib, *with_)
    rms0, rms1 = np.sqrt(np.mean(r0 * r0)), np.sqrt(np.mean(r1 * r1))
    if rms1 > (1.0 - KEEP_GAIN) * rms0:
        return False
    d = r0 * r0 - r1 * r1
    n, L = len(d), lib.window
    x = d - d.mean()
    lrv = np.sum(x * x) / n + 2.0 * sum((1.0 - j / (L + 1)) * np.sum(x[j:] * x[:-j]) / n
                                        for j in range(1, min(L, n - 1) + 1))
    return bool(d.mean() / math.sqrt(max(lrv, 1e-300) / n) >= DM_T)


def unphysical(e, coef):
    if e == "slider_spring":
        return coef["k_s"] < 0
    if e == "torque_constant_error":
        return coef["eps"] <= -1.0
    if e in NONNEG:
        return coef[{"crank_viscous_damping": "c_d", "slider_coulomb_friction": "f_c", "slider_viscous_friction": "c_s",
                     "motor_coulomb_friction": "tau_c", "current_lag": "t_c"}[e]] < 0
    return False


def stlsq(lib, groups, active):
    """Sequential thresholded least squares over whole effects (the masses never thresholded),
    with the screen's ridge: the whole library at once is degenerate (with eps, c_d and f_c
    free, every known scale of the equation, Kt, Bm and f_b, can be absorbed, and m1's column
    is Jm's), and the ridge picks the small-effects solution. Returns the surviving effects."""
    active = list(active)
    ry = float(np.sqrt(np.mean(lib.y[lib.est] ** 2)))
    while True:
        names, coef = fit(lib, groups, active, RIDGE_SCREEN)
        drop = []
        for e in active:
            # An effect's own part: the spring's stiffness column (its preload column is the
            # external force's).
            cols = ["k_s"] if e == "slider_spring" else groups[e]
            contrib = lib.matrix(cols, lib.est) @ np.array([coef[c] for c in cols])
            if np.sqrt(np.mean(contrib ** 2)) < STLSQ_THRESHOLD * ry:
                drop.append(e)
        if not drop:
            return active
        active = [e for e in active if e not in drop]


def select(lib, groups, pool):
    """Forward selection over the STLSQ survivors by the held-out equation error: add the
    effect that cuts the held-out RMS most, while it pays (`pays`) and keeps every sign
    physical; then drop any kept effect that no longer pays on top of the others."""
    active = []
    current = fit(lib, groups, active)
    while True:
        best, best_fit, best_rms = None, None, math.inf
        for e in pool:
            if e in active:
                continue
            trial = fit(lib, groups, active + [e])
            if any(unphysical(x, trial[1]) for x in active + [e]):
                continue
            r = held_rms(lib, *trial)
            if r < best_rms:
                best, best_fit, best_rms = e, trial, r
        if best is None or not pays(lib, current, best_fit):
            break
        active.append(best)
        current = best_fit
    changed = True
    while changed and active:
        changed = False
        for e in list(active):
            rest = [x for x in active if x != e]
            without = fit(lib, groups, rest)
            if not any(unphysical(x, without[1]) for x in rest) and not pays(lib, without, current):
                active = rest
                current = without
                changed = True
                break
    names, coef = current
    return active, names, coef


def best_ripple(lib, groups):
    """The ripple order that most reduces the held-out RMS of the baseline (masses) alone."""
    best, best_rms = None, math.inf
    for k, cols in lib.ripple.items():
        g = dict(groups)
        g["torque_ripple"] = cols
        names, coef = fit(lib, g, ["torque_ripple"])
        r = held_rms(lib, names, coef)
        if r < best_rms:
            best, best_rms = k, r
    return best


def orthonormal(A, Q=None):
    """Orthonormal basis of A's columns after projecting out Q's span (None when nothing
    remains above 1e-9 of A's own size)."""
    size = np.linalg.norm(A)
    if Q is not None:
        A = A - Q @ (Q.T @ A)
    U, s, _ = np.linalg.svd(A, full_matrices=False)
    if s.size == 0 or s[0] <= 1e-9 * size:
        return None
    return U[:, s > 1e-9 * s[0]]


def likeness(lib, ca, cb):
    """Largest canonical correlation of two column sets once the mass columns are projected
    out; 0 when either vanishes on the data (an effect absent from the data, e.g. the lag
    under a constant current, stands in for nothing)."""
    rows = lib.est
    Q = orthonormal(lib.matrix(lib.base, rows))
    A, B = lib.matrix(ca, rows), lib.matrix(cb, rows)
    qa, qb = orthonormal(A, Q), orthonormal(B, Q)
    if qa is None or qb is None:
        return 0.0
    return float(min(1.0, np.linalg.svd(qa.T @ qb, compute_uv=False).max()))


# ---------------------------------------------------------------- verdict tests


def residual_structured(lib, names, coef):
    """(structured?, p Ljung-Box, p angle F) of the residual, sampled every window."""
    rows = lib.mask
    r = lib.matrix(names, rows) @ np.array([coef[c] for c in names]) - lib.y[rows]
    th = lib.theta[rows]
    step = lib.window
    rd, thd = r[::step], th[::step]
    n = len(rd)
    p_lb = p_f = 1.0
    if n >= 20:
        x = rd - rd.mean()
        m = min(20, n // 5)
        acf = np.array([np.sum(x[:-k] * x[k:]) for k in range(1, m + 1)]) / np.sum(x * x)
        q = n * (n + 2) * np.sum(acf ** 2 / (n - np.arange(1, m + 1)))
        p_lb = float(stats.chi2.sf(q, m))
        bins = np.floor(np.mod(thd, 2 * np.pi) / (2 * np.pi) * 24).astype(int)
        groups = [rd[bins == b] for b in range(24) if np.sum(bins == b) >= 2]
        if len(groups) >= 3:
            p_f = float(stats.f_oneway(*groups).pvalue)
    return (p_lb < P_UNEXPLAINED or p_f < P_UNEXPLAINED), p_lb, p_f


# ---------------------------------------------------------------- parameters


def parameters(e, coef, k=None):
    if e == "crank_viscous_damping":
        return {"c_d": coef["c_d"]}
    if e == "slider_coulomb_friction":
        return {"f_c": coef["f_c"]}
    if e == "slider_viscous_friction":
        return {"c_s": coef["c_s"]}
    if e == "motor_coulomb_friction":
        return {"tau_c": coef["tau_c"]}
    if e == "external_slider_force":
        return {"f_e": coef["f_e"]}
    if e == "crank_imbalance":
        c, s = coef["mu_cos"], coef["mu_sin"]
        return {"mu_e": math.hypot(c, s), "psi": math.atan2(s, c)}
    if e == "torque_ripple":
        c, s = coef[f"rs{k}"], coef[f"rc{k}"]
        return {"a": math.hypot(c, s), "k": float(k), "psi": math.atan2(s, c)}
    if e == "torque_constant_error":
        return {"eps": coef["eps"]}
    if e == "current_lag":
        return {"t_c": coef["t_c"]}
    if e == "slider_spring":
        ks = coef["k_s"]
        return {"k_s": ks, "x0": coef["f_e"] / ks if ks > 0 else 0.0}
    raise ValueError(e)


# ---------------------------------------------------------------- one trace


def diagnose(path, P):
    t, theta, omega, iq = read_trace(path)
    lib = Library(t, theta, omega, iq, P)
    groups = dict(lib.groups)
    k = best_ripple(lib, groups) if lib.ripple else None
    if k is not None:
        groups["torque_ripple"] = lib.ripple[k]
    order = [e for e in CATALOGUE if e in groups]
    pool = stlsq(lib, groups, order)
    active, names, coef = select(lib, groups, pool)
    findings = []
    reported = [x for x in CATALOGUE if x in active]
    if "slider_spring" in reported and "external_slider_force" in reported:
        reported.remove("external_slider_force")  # its column is the spring's preload
    for e in reported:
        conf = []
        for o in CATALOGUE:
            if o == e or o not in groups:
                continue
            if e == "slider_spring" and o == "external_slider_force":
                conf.append(o)  # the preload column is the external force's
                continue
            if likeness(lib, groups[e], groups[o]) >= ALIKE:
                conf.append(o)
        findings.append({"effect": e, "parameters": parameters(e, coef, k),
                         "confounded_with": conf})
    bnames, bcoef = fit(lib, groups, [])
    base_rms = held_rms(lib, bnames, bcoef)
    ext_rms = held_rms(lib, names, coef)
    structured, p_lb, p_f = residual_structured(lib, bnames, bcoef)
    if findings:
        verdict = "effects_found"
    elif structured:
        verdict = "unexplained_residual"
    else:
        verdict = "no_significant_effect"
    return {
        "verdict": verdict,
        "findings": findings,
        "diagnostics": {
            "window_samples": lib.window, "dt": lib.dt, "noise_sd": lib.noise,
            "samples_used": int(lib.mask.sum()), "samples": lib.n,
            "ripple_k_tried_best": k,
            "held_out_rms_baseline": base_rms, "held_out_rms_extended": ext_rms,
            "baseline_masses": {c: bcoef[c] for c in ("m1", "m2", "m3")},
            "residual_ljung_box_p": p_lb, "residual_angle_f_p": p_f,
        },
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", required=True, help="known parameters JSON (as sc's --params)")
    ap.add_argument("--out", required=True, help="output directory (one <stem>.json per trace)")
    ap.add_argument("traces", nargs="+", metavar="TRACE.csv")
    a = ap.parse_args(argv)
    P = read_params(a.params)
    os.makedirs(a.out, exist_ok=True)
    for path in a.traces:
        start = time.perf_counter()
        try:
            rep = diagnose(path, P)
        except Exception as ex:  # a failed trace gets no report (the scorer counts it)
            print(f"{path}: failed: {ex!r}", file=sys.stderr)
            continue
        rep["elapsed_s"] = time.perf_counter() - start
        stem = os.path.splitext(os.path.basename(path))[0]
        with open(os.path.join(a.out, f"{stem}.json"), "w") as f:
            json.dump(rep, f, indent=1)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
