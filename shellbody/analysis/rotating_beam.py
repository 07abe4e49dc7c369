"""Reference for spin-ups: a rotating Euler-Bernoulli cantilever beam, with or without geometric
(centrifugal) stiffening, after Kane, Ryan & Banerjee (J. Guidance 10, 1987).

The chordwise deflection v(x, t) in the frame of the hub, which turns by theta(t), obeys

    rho A v_tt + EI v_xxxx - rho A theta_t^2 v - s (N v_x)_x = -rho A x theta_tt,
    N(x) = rho A theta_t^2 (L^2 - x^2) / 2,

with s = 1 with stiffening and 0 without.  A Galerkin projection on the first clamped-free beam
modes gives M q'' + (K + theta_t^2 (s G - S)) q = theta_tt F, integrated by scipy's solve_ivp.
"""
from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

BETA_L = (1.87510407, 4.69409113, 7.85475744, 10.99554073, 14.13716839)


def spin_up_profile(omega_s: float, T_s: float):
    """theta_t and theta_tt of the smooth spin-up to omega_s over T_s (then constant)."""
    def rate(t):
        return omega_s / T_s * (t - T_s / (2 * np.pi) * np.sin(2 * np.pi * t / T_s)) if t < T_s else omega_s

    def acceleration(t):
        return omega_s / T_s * (1 - np.cos(2 * np.pi * t / T_s)) if t < T_s else 0.0
    return rate, acceleration


def _modes(L: float, x: np.ndarray, n: int):
    """Clamped-free mode shapes and their first and second derivatives at x, (n, len(x)) each."""
    out = []
    for bl in BETA_L[:n]:
        b = bl / L
        sigma = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))
        bx = b * x
        out.append((np.cosh(bx) - np.cos(bx) - sigma * (np.sinh(bx) - np.sin(bx)),
                    b * (np.sinh(bx) + np.sin(bx) - sigma * (np.cosh(bx) - np.cos(bx))),
                    b * b * (np.cosh(bx) + np.cos(bx) - sigma * (np.sinh(bx) + np.sin(bx)))))
    return [np.array([m[k] for m in out]) for k in range(3)]


def tip_deflection(L: float, EI: float, rho_A: float, omega_s: float, T_s: float, times: np.ndarray,
                   stiffening: bool, n_modes: int = 4) -> np.ndarray:
    """v(L, t) at ``times`` (positive along the direction of rotation)."""
    nodes, weights = np.polynomial.legendre.leggauss(200)
    x, w = 0.5 * L * (nodes + 1), 0.5 * L * weights
    psi, d1, d2 = _modes(L, x, n_modes)
    M = rho_A * (psi * w) @ psi.T
    K = EI * (d2 * w) @ d2.T
    G = (d1 * w * rho_A * (L**2 - x**2) / 2) @ d1.T
    F = -rho_A * psi @ (w * x)
    rate, acceleration = spin_up_profile(omega_s, T_s)
    Minv = np.linalg.inv(M)
    s = 1.0 if stiffening else 0.0

    def rhs(t, y):
        q, qd = y[:n_modes], y[n_modes:]
        stiffness = K + rate(t) ** 2 * (s * G - M)
        return np.concatenate([qd, Minv @ (acceleration(t) * F - stiffness @ q)])

    sol = solve_ivp(rhs, (0.0, float(times[-1])), np.zeros(2 * n_modes), t_eval=times, rtol=1e-9, atol=1e-12,
                    max_step=0.01)
    tip = _modes(L, np.array([L]), n_modes)[0][:, 0]
    return tip @ sol.y[:n_modes]
