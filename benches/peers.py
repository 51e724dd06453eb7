"""The peers of `make bench`: the paper's closed loop (proposed controller, both disturbances)
simulated the ways one would without flexjoint's engine.

- ``numpy_loop``: the sampled-data loop written per step in Python with NumPy (the DOB filters
  as matrices, RK4 on arrays) — the same discrete arithmetic as the engine (paper eqs. 1, 2, 10,
  27, 29-34; T-eqs. 6, 9, 10, 17).
- ``solve_ivp_run``: the loop in continuous time with SciPy's ``solve_ivp`` (RK45, default
  tolerances) and a Python right-hand side: plant eq. 1, the DOB filters Q(s) and
  Q(s) G_n^-1(s) (eq. 9 with erratum E1, T-eq. 9b) as continuous states, the ISMC nominal model
  z4' = (u0 - tau)/B0 (T-eq. 17) and u_d = -d_max sign(sigma) (eq. 34) evaluated inside the
  right-hand side.
"""

from __future__ import annotations

import math
import time

import numpy as np

import flexjoint


def _terms(scenario, table, name):
    return [(t["kind"], t["amplitude"], t["omega"], t["phase"], t["t0"]) for t in scenario.data[table][name]]


def _signal(terms, t):
    """A signal's value (T-eqs. of docs/scenarios: constant, step, sine terms)."""
    v = 0.0
    for kind, a, w, ph, t0 in terms:
        if kind == "constant":
            v += a
        elif t >= t0:
            v += a if kind == "step" else a * math.sin(w * (t - t0) + ph)
    return v


def _gains(scenario):
    d = scenario.data
    plant = {k: d["plant"][k] * d["mismatch"][k] for k in ("M", "mgl", "K", "D", "B")}
    return plant, scenario.model, d["controller"]["B0"], d["controller.link"], d["controller.idapbc"], d["controller.ismc"]


def numpy_loop(scenario, steps: int) -> np.ndarray:
    """Runs ``steps`` periods of the sampled-data loop in Python/NumPy; returns the final state."""
    plant, model, b0, link, ida, ismc = _gains(scenario)
    ts = scenario.get("sim.Ts")
    ref, tf, te = (_terms(scenario, "reference", "q_d"), _terms(scenario, "disturbance", "tau_f"),
                   _terms(scenario, "disturbance", "tau_ext"))
    f = flexjoint.Controller(scenario).dob_filters()
    qa, qb, qc, qd = (np.asarray(v, dtype=float) for v in f["Q"])
    ga, gb, gc, gd = (np.asarray(v, dtype=float) for v in f["QGinv"])
    q_rest = np.linalg.solve(np.eye(len(qb)) - qa, qb)
    g_rest = np.linalg.solve(np.eye(len(gb)) - ga, gb)
    ratio = model["B"] / b0
    M, mgl, K, D, B = (plant[k] for k in ("M", "mgl", "K", "D", "B"))

    def deriv(tt, x, tau_m):
        tau = K * (x[2] - x[0]) + D * (x[3] - x[1])
        return np.array([x[1], (tau + _signal(te, tt) - mgl * math.sin(x[0])) / M, x[3],
                         (tau_m + _signal(tf, tt) - tau) / B])

    x = np.zeros(4)
    qx = gx = None
    z4 = 0.0
    h = ts
    for k in range(steps):
        t = k * ts
        q, dq, th, dth = x
        q_d = _signal(ref, t)
        tau = model["K"] * (th - q) + model["D"] * (dth - dq)
        th_c = q_d + link["kp"] * (q_d - q) + link["kd"] * (0.0 - dq)
        if qx is None:
            qx, gx, z4 = q_rest * q, g_rest * q, dth
        dhat = (gd * q + gc @ gx) - (qc @ qx)
        th_d = th_c - dhat
        gx = ga @ gx + gb * q
        qx = qa @ qx + qb * th_d
        u0 = ida["Kd"] * dth + ida["Kp_prime"] * (th - th_d) + ida["Kf"] * (th - q)
        sigma = (dth - z4) / b0
        u_d = -ismc["d_max"] * np.sign(sigma)
        z4 += ts * (u0 - tau) / b0
        tau_m = ratio * (u0 + u_d) + (1.0 - ratio) * tau
        k1 = deriv(t, x, tau_m)
        k2 = deriv(t + 0.5 * h, x + 0.5 * h * k1, tau_m)
        k3 = deriv(t + 0.5 * h, x + 0.5 * h * k2, tau_m)
        k4 = deriv(t + h, x + h * k3, tau_m)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _lag_chain(m, w):
    a = np.diag(np.full(m, -w)) + np.diag(np.full(m - 1, w), -1)
    b = np.zeros(m)
    b[0] = w
    c = np.zeros(m)
    c[-1] = 1.0
    return a, b, c, 0.0


def _series(first, second):
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    n1, n2 = len(b1), len(b2)
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = a1
    a[n1:, n1:] = a2
    a[n1:, :n1] = np.outer(b2, c1)
    return a, np.concatenate([b1, b2 * d1]), np.concatenate([d2 * c1, c2]), d2 * d1


def _continuous_dob(m, w, model):
    """Q(s) = w^m/(s+w)^m and Q(s) G_n^-1(s) = [w/(s+w)]^(m-1) w (M s^2 + D s + K)/((s+w)(D s + K))."""
    M, D, K = model["M"], model["D"], model["K"]
    b2, b1, b0, a1, a0 = w * M / D, w, w * K / D, K / D + w, w * K / D
    biquad = (np.array([[0.0, 1.0], [-a0, -a1]]), np.array([0.0, 1.0]), np.array([b0 - b2 * a0, b1 - b2 * a1]), b2)
    q = _lag_chain(m, w)
    qg = biquad if m == 1 else _series(_lag_chain(m - 1, w), biquad)
    return q, qg


def solve_ivp_run(scenario, t_end: float):
    """Integrates the continuous-time closed loop to ``t_end`` with ``scipy.integrate.solve_ivp``;
    returns (wall time [s], right-hand-side evaluations, final state)."""
    from scipy.integrate import solve_ivp

    plant, model, b0, link, ida, ismc = _gains(scenario)
    d = scenario.data["controller.dob"]
    (qa, qb, qc, _), (ga, gb, gc, gd) = _continuous_dob(d["order"], d["cutoff"], model)
    nq, ng = len(qb), len(gb)
    ref, tf, te = (_terms(scenario, "reference", "q_d"), _terms(scenario, "disturbance", "tau_f"),
                   _terms(scenario, "disturbance", "tau_ext"))
    ratio = model["B"] / b0
    M, mgl, K, D, B = (plant[k] for k in ("M", "mgl", "K", "D", "B"))
    calls = [0]

    def rhs(t, s):
        calls[0] += 1
        q, dq, th, dth = s[:4]
        qx, gx, z4 = s[4:4 + nq], s[4 + nq:4 + nq + ng], s[-1]
        q_d = _signal(ref, t)
        tau = model["K"] * (th - q) + model["D"] * (dth - dq)
        th_c = q_d + link["kp"] * (q_d - q) - link["kd"] * dq
        dhat = (gc @ gx + gd * q) - qc @ qx
        th_d = th_c - dhat
        u0 = ida["Kd"] * dth + ida["Kp_prime"] * (th - th_d) + ida["Kf"] * (th - q)
        sigma = (dth - z4) / b0
        tau_m = ratio * (u0 - ismc["d_max"] * np.sign(sigma)) + (1.0 - ratio) * tau
        tau_p = K * (th - q) + D * (dth - dq)
        return np.concatenate([
            [dq, (tau_p + _signal(te, t) - mgl * math.sin(q)) / M, dth, (tau_m + _signal(tf, t) - tau_p) / B],
            qa @ qx + qb * th_d, ga @ gx + gb * q, [(u0 - tau) / b0]])

    s0 = np.zeros(4 + nq + ng + 1)
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_end), s0, method="RK45")
    return time.perf_counter() - t0, calls[0], sol.y[:4, -1]
