"""Linear analysis of the closed loop: linearisation at its rest point, poles, margins, disturbance gains.

The closed loop of a scenario (plant eq. 1, DOB filters T-eqs. 9-9b, link PD T-eq. 6, gravity
feed-forward T-eq. 8, IDA-PBC law eq. 27 or T-eq. 15, inertia reduction eq. 2; the ISMC off)
is linear except for gravity, so its linearisation at the rest point q* (T-eq. 33; q* = q_d
whenever the DOB is fed the command) only replaces mgl sin q by mgl cos(q*) (q - q*)
(T-eq. 30). Signals are deviations from that rest point. ``docs/theory.md``, section "Linear
analysis", derives it.

Two forms:

- continuous (default): the DOB filters as their continuous transfer functions, exact in the
  limit Ts -> 0, the form for Bode plots;
- ``discrete=True``: the sampled-data loop at Ts — plant discretised by ZOH (T-eq. 10), the
  core's own discretised filters (``Controller.dob_filters()``), disturbances held over the
  period — whose spectral radius says whether the chosen Ts is stable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np
import scipy.linalg

from .chain import one_link
from .scenario import Scenario, ScenarioError

INPUTS = ["q_d", "tau_f", "tau_ext"]
OUTPUTS = ["e", "th_d", "tau_m"]


def reference_value(scenario: Scenario) -> float:
    """The steady part of the reference q_d (its final value without the sine terms) [rad]."""
    return _steady(scenario, "reference.q_d")


def _steady(scenario: Scenario, key: str) -> float:
    """The final value of a signal without its sines: its constant, step and quintic terms."""
    return float(sum(t["amplitude"] for t in scenario.get(key) if t["kind"] in ("constant", "step", "quintic")))


def equilibrium(scenario: Scenario) -> dict:
    """The rest point of the closed loop (ISMC off) for the steady reference and disturbances (T-eq. 33).

    At rest q' = th' = 0 and both DOB filters sit at their DC gain 1, so dhat = q - v, with
    v = th_d (command: th_c = q, hence q = q_d unless a feed-forward offsets th_c) or v = th
    (measured: th_d = th_c - q + th). Link and motor balance, eq. 1 with eq. 2:
    K (th - q) + D 0 - mgl sin q + tau_ext = 0 and tau_m(q, th) - K (th - q) + tau_f = 0,
    solved for (q, th).

    Returns
    -------
    dict
        q, th, th_d [rad] and the static link error e = q - q_d [rad].
    """
    import scipy.optimize

    data = scenario.data
    p, mdl = physical_plant(scenario), scenario.model
    c, link, dob, ida = data["controller"], data["controller.link"], data["controller.dob"], data["controller.idapbc"]
    b0 = c["B0"]
    q_d = reference_value(scenario)
    tau_f, tau_ext = _steady(scenario, "disturbance.tau_f"), _steady(scenario, "disturbance.tau_ext")
    ff = mdl["mgl"] * math.sin(q_d) / mdl["K"] if c["gravity_ff"] else 0.0

    def th_d_of(q, th):
        th_c = q_d + link["kp"] * (q_d - q) + ff
        if not dob["enabled"]:
            return th_c
        if dob["input"] == "command":
            return None  # th_c = q fixes q; th_d is then free and solved for
        return th_c - q + th

    def motor_torque(q, th, th_d):
        if ida["law"] == "paper":
            u0 = ida["Kp_prime"] * (th - th_d) + ida["Kf"] * (th - q)
        else:
            u0 = -(1 + 2 * ida["r5"] * b0) * ida["Kp"] * (th - th_d) - 2 * ida["r5"] * b0 * mdl["K"] * (th - q)
        tau_hat = mdl["K"] * (th - q)
        return mdl["B"] / b0 * u0 + (1 - mdl["B"] / b0) * tau_hat

    def residual(z):
        if dob["enabled"] and dob["input"] == "command":
            q, th, th_d = z
            link_pd = q_d + link["kp"] * (q_d - q) + ff - q  # th_c = q
        else:
            q, th = z
            th_d, link_pd = th_d_of(q, th), None
        tau = p["K"] * (th - q)
        eqs = [tau - p["mgl"] * math.sin(q) + tau_ext, motor_torque(q, th, th_d) - tau + tau_f]
        return eqs + ([link_pd] if link_pd is not None else [])

    th0 = q_d + p["mgl"] * math.sin(q_d) / p["K"]
    command = dob["enabled"] and dob["input"] == "command"
    z0 = [q_d, th0, th0] if command else [q_d, th0]
    z, info, ok, msg = scipy.optimize.fsolve(residual, z0, full_output=True, xtol=1e-12)
    if max(abs(v) for v in residual(z)) > 1e-8:
        raise ScenarioError(f"{scenario.name}: no rest point of the closed loop found near q_d ({msg})")
    q, th = float(z[0]), float(z[1])
    th_d = float(z[2]) if command else float(th_d_of(q, th))
    return {"q": q, "th": th, "th_d": th_d, "e": q - q_d}


def operating_point(scenario: Scenario) -> float:
    """q*: the link angle of the closed loop's rest point (T-eq. 33), where gravity is linearised [rad]."""
    return equilibrium(scenario)["q"]


# --- DOB filters in continuous time (mirrors crates/flexjoint-core/src/filter.rs) ------------

def _lag_chain(order: int, w: float):
    """Q(s) = w^m/(s + w)^m as ``order`` lags in series (eq. 9 with E1)."""
    a = np.zeros((order, order))
    for i in range(order):
        a[i, i] = -w
        if i > 0:
            a[i, i - 1] = w
    b = np.zeros((order, 1))
    c = np.zeros((1, order))
    if order:
        b[0, 0] = w
        c[0, -1] = 1.0
        d = np.zeros((1, 1))
    else:
        d = np.ones((1, 1))
    return a, b, c, d


def _series(first, second):
    """y = second(first(u)) for state-space tuples (A, B, C, D)."""
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.block([[a1, np.zeros((n1, n2))], [b2 @ c1, a2]])
    b = np.vstack([b1, b2 @ d1])
    c = np.hstack([d2 @ c1, c2])
    return a, b, c, d2 @ d1


def dob_filters_continuous(order: int, w: float, m: float, d: float, k: float):
    """Continuous Q(s) and Q(s) G_n^-1(s) of the DOB as (A, B, C, D) tuples (T-eqs. 9, 9b).

    Q G_n^-1 = [w/(s+w)]^(m-1) * w (M s^2 + D s + K)/((s + w)(D s + K)): m - 1 lags, then one
    biproper section (b2 s^2 + b1 s + b0)/(s^2 + a1 s + a0) in controllable canonical form.
    """
    b2, b1, b0, a1, a0 = w * m / d, w, w * k / d, k / d + w, w * k / d
    section = (np.array([[0.0, 1.0], [-a0, -a1]]), np.array([[0.0], [1.0]]),
               np.array([[b0 - b2 * a0, b1 - b2 * a1]]), np.array([[b2]]))
    return _lag_chain(order, w), _series(_lag_chain(order - 1, w), section)


def _as_matrices(a, b, c, d):
    """(A, B, C, D) as 2-D arrays of shapes (n, n), (n, 1), (1, n), (1, 1)."""
    n = len(b)
    return (np.array(a, dtype=float).reshape(n, n), np.array(b, dtype=float).reshape(n, 1),
            np.array(c, dtype=float).reshape(1, n), np.array([[float(d)]]))


_ZOH_CACHE: dict = {}


def _zoh(a: np.ndarray, b: np.ndarray, ts: float):
    """Ad = e^{A Ts}, Bd = int_0^Ts e^{A s} ds B from the augmented exponential (T-eq. 10).

    Remembered per (A, B, Ts): the plant does not depend on the controller, so a tuner's
    candidates share the discretisation of each of its corners.
    """
    key = (a.tobytes(), b.tobytes(), a.shape, b.shape, ts)
    if key not in _ZOH_CACHE:
        if len(_ZOH_CACHE) > 4096:
            _ZOH_CACHE.clear()
        _ZOH_CACHE[key] = _zoh_uncached(a, b, ts)
    return _ZOH_CACHE[key]


def _zoh_uncached(a: np.ndarray, b: np.ndarray, ts: float):
    n, m = a.shape[0], b.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = a, b
    e = scipy.linalg.expm(aug * ts)
    return e[:n, :n], e[:n, n:]


# --- the closed loop ------------------------------------------------------------------------

def physical_plant(scenario: Scenario) -> dict:
    """The plant the run integrates (M, mgl, K, D, B): ``plant`` with any ``mismatch`` factors applied."""
    return dict(scenario.to_core()["plant"])


def _check_linear_scope(scenario: Scenario) -> dict:
    """The motor friction slope at th' = 0; refuses what the linear model cannot represent."""
    core = scenario.to_core()
    sensor = core.get("sensor")
    if sensor and sensor.get("delay", 0):
        raise ScenarioError(f"sensor.delay = {sensor['delay']}: the linear analysis models an undelayed sensor; "
                            "allowed values are 0")
    friction = core.get("friction") or {}
    # T-eq. 43 linearised at th' = 0: -(b_v + F_c / v_s) th'.
    slope = friction.get("viscous", 0.0) + (friction.get("coulomb", 0.0) / friction["speed"]
                                            if friction.get("coulomb", 0.0) else 0.0)
    return {"friction_slope": slope}


#: Where the loop can be broken: the motor reference th_d (what the IDA-PBC law is given) and
#: the motor input tau_m (what the plant is given).
BREAK_POINTS = ("th_d", "tau_m")
_DISCRETE_DOB_CACHE: dict = {}


def _discrete_dob_filters(scenario: Scenario):
    """The core's discretised Q and Q G_n^-1 for this scenario's DOB design, computed once per
    design (order, cut-off, nominal M, D, K, Ts): a tuner's corners share them."""
    data = scenario.data
    dob, mdl = data["controller.dob"], data["model"]
    key = (dob["order"], dob["cutoff"], mdl["M"], mdl["D"], mdl["K"], data["sim"]["Ts"])
    if key not in _DISCRETE_DOB_CACHE:
        from .api import Controller

        f = Controller(scenario.with_values({"controller.ismc.enabled": False})).dob_filters()
        if len(_DISCRETE_DOB_CACHE) > 4096:
            _DISCRETE_DOB_CACHE.clear()
        _DISCRETE_DOB_CACHE[key] = tuple(_as_matrices(*f[name]) for name in ("Q", "QGinv"))
    return _DISCRETE_DOB_CACHE[key]


def _build(scenario: Scenario, discrete: bool, break_at: str | None):
    if break_at not in (None,) + BREAK_POINTS:
        raise ValueError(f"break_at = {break_at!r}: allowed values are None, {', '.join(BREAK_POINTS)}")
    data = scenario.data
    scope = _check_linear_scope(scenario)
    p, mdl = physical_plant(scenario), scenario.model
    c = data["controller"]
    link, dob, ida = data["controller.link"], data["controller.dob"], data["controller.idapbc"]
    b0 = c["B0"]
    q_star = operating_point(scenario)

    if dob["enabled"]:
        if discrete:
            qf, gf = _discrete_dob_filters(scenario)
        else:
            qf, gf = dob_filters_continuous(dob["order"], dob["cutoff"], mdl["M"], mdl["D"], mdl["K"])
        if abs(qf[3][0, 0]) > 0:
            raise ValueError("Q(s) must be strictly proper")
    else:
        qf = gf = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1)))
    nq, ng = qf[0].shape[0], gf[0].shape[0]
    nx = 4 + ng + nq
    extra = list(INPUTS) + ([f"{break_at}_in"] if break_at else [])
    width = nx + len(extra)

    def u(i):  # the linear expression "z_i" over z = [states, inputs]
        v = np.zeros(width)
        v[i] = 1.0
        return v

    qv, dqv, thv, dthv = (u(i) for i in range(4))
    qd, tf, te = u(nx), u(nx + 1), u(nx + 2)
    g_slots, q_slots = slice(4, 4 + ng), slice(4 + ng, nx)

    # Link PD, T-eq. 6 (q_d' = 0: a step reference), and gravity feed-forward, T-eq. 8.
    th_c = (1 + link["kp"]) * qd - link["kp"] * qv - link["kd"] * dqv
    if c["gravity_ff"]:
        th_c = th_c + mdl["mgl"] * math.cos(reference_value(scenario)) / mdl["K"] * qd
    # DOB, T-eq. 9: dhat = Q G_n^-1 [q] - Q [v]; th_d = th_c - dhat (eq. 10).
    if dob["enabled"]:
        dhat = np.zeros_like(qv)
        dhat[g_slots] = gf[2][0]
        dhat += gf[3][0, 0] * qv
        dhat[q_slots] -= qf[2][0]
        th_d = th_c - dhat
        v = th_d if dob["input"] == "command" else thv
    else:
        th_d = th_c
    th_d_motor = u(nx + 3) if break_at == "th_d" else th_d
    # IDA-PBC: eq. 27 as printed, or T-eq. 15.
    if ida["law"] == "paper":
        u0 = ida["Kd"] * dthv + ida["Kp_prime"] * (thv - th_d_motor) + ida["Kf"] * (thv - qv)
    else:
        kp_, r4, r5 = ida["Kp"], ida["r4"], ida["r5"]
        u0 = ((mdl["D"] - r4 * b0**2) * dthv - 2 * mdl["D"] * dqv - (1 + 2 * r5 * b0) * kp_ * (thv - th_d_motor)
              - 2 * r5 * b0 * mdl["K"] * (thv - qv))
    # Inertia reduction, eq. 2, with the model's joint torque.
    tau_hat = mdl["K"] * (thv - qv) + mdl["D"] * (dthv - dqv)
    ratio = mdl["B"] / b0
    tau_m = ratio * u0 + (1 - ratio) * tau_hat

    # Plant eq. 1 linearised at q*: gravity stiffness mgl cos q* (T-eq. 30).
    kg = p["mgl"] * math.cos(q_star)
    ap = np.array([[0, 1, 0, 0],
                   [-(p["K"] + kg) / p["M"], -p["D"] / p["M"], p["K"] / p["M"], p["D"] / p["M"]],
                   [0, 0, 0, 1],
                   [p["K"] / p["B"], p["D"] / p["B"], -p["K"] / p["B"], -(p["D"] + scope["friction_slope"]) / p["B"]]])
    bp = np.array([[0, 0, 0], [0, 0, 1 / p["M"]], [0, 0, 0], [1 / p["B"], 1 / p["B"], 0]])  # tau_m, tau_f, tau_ext
    if discrete:
        ap, bp = _zoh(ap, bp, data["sim"]["Ts"])
    xp = np.vstack([qv, dqv, thv, dthv])
    tau_m_plant = u(nx + 3) if break_at == "tau_m" else tau_m
    rows = ap @ xp + np.outer(bp[:, 0], tau_m_plant) + np.outer(bp[:, 1], tf) + np.outer(bp[:, 2], te)
    filt_rows = []
    if dob["enabled"]:
        for i in range(ng):
            r = np.zeros_like(qv)
            r[g_slots] = gf[0][i]
            filt_rows.append(r + gf[1][i, 0] * qv)
        for i in range(nq):
            r = np.zeros_like(qv)
            r[q_slots] = qf[0][i]
            filt_rows.append(r + qf[1][i, 0] * v)
    rows = np.vstack([rows] + filt_rows) if filt_rows else rows
    tau_p = p["K"] * (thv - qv) + p["D"] * (dthv - dqv)
    outs = {"e": qv - qd, "th_d": th_d, "tau_m": tau_m, "q": qv, "th": thv, "u0": u0,
            "motor_balance": tau_m - tau_p}  # B th'' at rest (eq. 1): zero in equilibrium
    states = ["q", "dq", "th", "dth"] + [f"dob.QGinv{i}" for i in range(ng)] + [f"dob.Q{i}" for i in range(nq)]
    return rows, outs, states, extra, nx


def linearize(scenario: Scenario, discrete: bool = False) -> control.StateSpace:
    """The closed loop linearised at its rest point, ISMC off (T-eq. 30).

    The rest point (T-eq. 33) is q_d itself when the DOB is fed the command.

    Parameters
    ----------
    scenario : Scenario
        Any scenario; ``controller.ismc`` is ignored (the ISMC is off in the linear model).
    discrete : bool
        False: continuous filters (Ts -> 0). True: the sampled-data loop at ``sim.Ts`` with the
        core's discretised filters, the plant discretised by ZOH, disturbances held per period.

    Returns
    -------
    control.StateSpace
        Inputs ``q_d, tau_f, tau_ext`` [rad, N m, N m] (deviations; q_d' is not fed forward),
        outputs ``e, th_d, tau_m`` [rad, rad, N m] (deviations from the equilibrium),
        states ``q, dq, th, dth`` then the DOB filter states.
    """
    rows, outs, states, extra, nx = _build(scenario, discrete, None)
    c = np.vstack([outs[n] for n in OUTPUTS])
    return control.ss(rows[:, :nx], rows[:, nx:], c[:, :nx], c[:, nx:], scenario.get("sim.Ts") if discrete else 0,
                      inputs=INPUTS, outputs=OUTPUTS, states=states, name=f"{scenario.name} (linearised)")


def motor_reference_loop(scenario: Scenario, discrete: bool = False) -> control.StateSpace:
    """The loop broken at the motor reference: input th_d as the motor law sees it, outputs.

    Returns
    -------
    control.StateSpace
        Input ``th_d_in`` (what the IDA-PBC law is given); outputs ``th_d`` (what the DOB computes),
        ``th`` and ``q``. With q_d and the disturbances at zero, closing th_d_in = th_d gives back
        :func:`linearize`; the loop gain in the negative-feedback convention is L = -th_d/th_d_in
        (T-eq. 31).
    """
    rows, outs, states, extra, nx = _build(scenario, discrete, "th_d")
    names = ["th_d", "th", "q"]
    c = np.vstack([outs[n] for n in names])
    sel = nx + 3
    return control.ss(rows[:, :nx], rows[:, sel:sel + 1], c[:, :nx], c[:, sel:sel + 1],
                      scenario.get("sim.Ts") if discrete else 0, inputs=["th_d_in"], outputs=names, states=states)


def broken_loop(scenario: Scenario, at: str, discrete: bool = False) -> control.StateSpace:
    """The loop gain L with the loop broken at ``at`` (one of :data:`BREAK_POINTS`), in the
    negative-feedback convention: L = -y/u for the signal u fed in at the break and y the same
    signal as the controller (th_d) or the controller's torque (tau_m) computes it (T-eq. 31).

    Disturbances and q_d are at zero; closing u = y gives back :func:`linearize`.
    """
    rows, outs, states, extra, nx = _build(scenario, discrete, at)
    sel = nx + 3
    out = outs[at]
    return control.ss(rows[:, :nx], rows[:, sel:sel + 1], -out[:nx].reshape(1, -1), -out[sel:sel + 1].reshape(1, 1),
                      scenario.get("sim.Ts") if discrete else 0, inputs=[f"{at}_in"], outputs=[f"L_{at}"],
                      states=states, name=f"L at {at}")


def measurement_feedthrough(scenario: Scenario) -> np.ndarray:
    """d tau_m / d(measured q, q', th, th') at fixed controller states [N m per unit].

    The controller reads the state only through its measurement, so these are the gains with
    which sensor noise, white at the sample rate, reaches the motor torque within the same
    period; its standard deviation is about |gains * sigma| (T-eq. 51), the dynamic part of
    the response being low-pass.
    """
    rows, outs, states, extra, nx = _build(scenario, True, None)
    return np.asarray(outs["tau_m"][:4], dtype=float)


def motor_dc_gains(scenario: Scenario) -> tuple[float, float]:
    """DC gain th/th_d of the motor loop: with the link held at q*, and with the link free (T-eq. 34).

    Held: the motor law against the spring alone; for the paper's gains |K_p'|/(K + |K_f| + |K_p'|)
    = 10/115. Free: the link settles against its gravity stiffness mgl cos q* (T-eq. 30). The DOB's
    nominal model G_n assumes th = th_d, a gain of 1 (T-eq. 35).
    """
    rows, outs, states, extra, nx = _build(scenario, False, "th_d")
    bal = outs["motor_balance"]
    held = -bal[nx + 3] / bal[2]
    # Link free: solve the static plant rows (q' = th' = 0) for q, th per unit th_d_in.
    p = physical_plant(scenario)
    kg = p["mgl"] * math.cos(operating_point(scenario))
    # link: K (th - q) = kg q ; motor: bal_q q + bal_th th + bal_in = 0
    a = np.array([[-(p["K"] + kg), p["K"]], [bal[0], bal[2]]])
    q_th = np.linalg.solve(a, np.array([0.0, -bal[nx + 3]]))
    return float(held), float(q_th[1])


def ideal_motor_gain(scenario: Scenario, omega: float) -> complex:
    """e/tau_ext at ``omega`` if the motor tracked its reference exactly (th = th_d).

    The DOB's design assumption (T-eq. 35): the link G(s) = (D s + K)/(M s^2 + D s + K + mgl cos q*)
    driven by th = u_b, with u_b (1 - Q) = th_c - Q G_n^-1 q and th_c = -(k_p + k_d s) q
    (deviations), so e/tau_ext = P_d/(1 + G C), C = (k_p + k_d s + Q G_n^-1)/(1 - Q),
    P_d = 1/(M s^2 + D s + K + mgl cos q*). Without the DOB, C = k_p + k_d s.
    """
    data = scenario.data
    p, mdl, link, dob = physical_plant(scenario), scenario.model, data["controller.link"], data["controller.dob"]
    sv = 1j * omega
    kg = p["mgl"] * math.cos(operating_point(scenario))
    den = p["M"] * sv**2 + p["D"] * sv + p["K"] + kg
    g, pd = (p["D"] * sv + p["K"]) / den, 1 / den
    c = link["kp"] + link["kd"] * sv
    if dob["enabled"]:
        q = (dob["cutoff"] / (sv + dob["cutoff"])) ** dob["order"]
        gn = (mdl["D"] * sv + mdl["K"]) / (mdl["M"] * sv**2 + mdl["D"] * sv + mdl["K"])
        c = (c + q / gn) / (1 - q)
    return complex(pd / (1 + g * c))


def sine_frequencies(scenario: Scenario) -> list[float]:
    """Angular frequencies of the sine terms of tau_f and tau_ext [rad/s], none if there are none."""
    return sorted({t["omega"] for key in ("disturbance.tau_f", "disturbance.tau_ext")
                   for t in scenario.get(key) if t["kind"] == "sine" and t["omega"] > 0})


def disturbance_frequencies(scenario: Scenario) -> list[float]:
    """Angular frequencies of the sine terms of tau_f and tau_ext [rad/s] (5 rad/s if none)."""
    return sine_frequencies(scenario) or [5.0]


def gain(sys: control.StateSpace, inp: str, out: str, omega: float) -> complex:
    """The frequency response of ``sys`` from ``inp`` to ``out`` at ``omega`` [rad/s]."""
    i, o = sys.input_labels.index(inp), sys.output_labels.index(out)
    a, b, c, d = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    z = np.exp(1j * omega * sys.dt) if sys.isdtime(strict=True) else 1j * omega
    return complex((c[o] @ np.linalg.solve(z * np.eye(a.shape[0]) - a, b[:, i]) + d[o, i]))


def predicted_error_amplitude(scenario: Scenario, sys: control.StateSpace | None = None) -> float:
    """Steady-state amplitude of e for the scenario's sine disturbances, by superposition [rad].

    The terms' magnitudes are added, not their phasors: exact for one sine, or for several whose
    responses in e share one phase (same frequency, input and phase); an upper bound otherwise
    (the paper's tau_f and tau_ext at 5 rad/s: 0.2758 rad, where their phasors add to 0.2744
    rad). The tuner's objective (T-eq. 52) is this bound; a robot's amplitudes add phasors
    (``chain_analysis.predicted_amplitudes``).
    """
    sys = linearize(scenario) if sys is None else sys
    return sum(amplitude * abs(gain(sys, inp, "e", omega)) for inp, amplitude, omega in sine_terms(scenario))


def sine_terms(scenario: Scenario) -> list[tuple[str, float, float]]:
    """(input, |amplitude|, omega) of every sine term of tau_f and tau_ext."""
    return [(inp, abs(t["amplitude"]), t["omega"])
            for key, inp in (("disturbance.tau_f", "tau_f"), ("disturbance.tau_ext", "tau_ext"))
            for t in scenario.get(key) if t["kind"] == "sine"]


def has_sine_disturbance(scenario: Scenario) -> bool:
    """True if tau_f or tau_ext has a sine term (else the gains are given at the paper's 5 rad/s)."""
    return bool(sine_frequencies(scenario))


@dataclass
class Analysis:
    """Everything ``flexjoint analyze`` reports (see :func:`analyze`).

    ``predicted_amplitude`` is None when the linearised loop (continuous or sampled) is unstable:
    there is then no steady state to predict.
    """

    scenario: Scenario
    closed_loop: control.StateSpace
    poles: np.ndarray
    stable: bool
    discrete_radius: float
    discrete_stable: bool
    margins: dict
    motor_dc_gain: float
    motor_dc_gain_held: float
    gains: dict
    predicted_amplitude: float | None
    operating_point: float
    rest: dict

    def __repr__(self) -> str:
        verdict = "stable" if self.stable and self.discrete_stable else "UNSTABLE"
        m = self.margins
        return (f"Analysis({self.scenario.name!r}: {verdict}, spectral radius {self.discrete_radius:.9f} at "
                f"Ts = {self.scenario.get('sim.Ts'):g} s, {_phase_margin_text(m)}, "
                f"predicted amplitude of e: {_amplitude_text(self)})")

    @property
    def has_dob(self) -> bool:
        return bool(self.scenario.get("controller.dob.enabled"))

    def lines(self) -> list[str]:
        """The report as text lines, the stability verdict first."""
        return (self._verdict_lines() + self._pole_lines() + self._loop_lines() + self._gain_lines()
                + [f"predicted steady-state amplitude of e (no ISMC): {_amplitude_text(self)}"])

    def _verdict_lines(self) -> list[str]:
        s, r = self.scenario, self.rest
        return [f"{s.name}: closed loop linearised at q* = {self.operating_point:g} rad, ISMC off: "
                + ("STABLE" if self.stable else "UNSTABLE")
                + f"; sampled at Ts = {s.get('sim.Ts'):g} s: spectral radius {self.discrete_radius:.9f} "
                + ("(stable)" if self.discrete_stable else "(UNSTABLE)"),
                f"rest point (T-eq. 33): q = {r['q']:.7g} rad (static error e = {r['e']:.4g} rad), "
                f"th = {r['th']:.7g} rad, th_d = {r['th_d']:.7g} rad, th - th_d = {r['th'] - r['th_d']:.5g} rad"]

    def _pole_lines(self) -> list[str]:
        out = ["closed-loop poles [1/s]:"]
        for p in sorted(self.poles, key=lambda z: (z.real, z.imag)):
            if p.imag < -1e-9:
                continue
            wn = abs(p)
            zeta = -p.real / wn if wn > 0 else float("nan")
            txt = f"{p.real:.6g}" + (f" +/- {p.imag:.6g}j" if p.imag > 1e-9 else "")
            out.append(f"  {txt:34s} |p| = {wn:10.5g}  zeta = {zeta:8.4f}")
        return out

    def _loop_lines(self) -> list[str]:
        m = self.margins
        nominal = " (the DOB's nominal model assumes 1)" if self.has_dob else ""
        return ["loop broken at the motor reference th_d (L = -th_d/th_d_in):",
                f"  {_gain_margin_text(m)}, {_phase_margin_text(m)}, {_stability_margin_text(m)}",
                f"  motor loop DC gain th/th_d: {self.motor_dc_gain_held:.5g} with the link held, "
                f"{self.motor_dc_gain:.5g} with the link free{nominal}"]

    def _gain_lines(self) -> list[str]:
        where = ("at the disturbance frequency" if has_sine_disturbance(self.scenario)
                 else "at 5 rad/s (the scenario has no sine disturbance; the paper's frequency)")
        out = [f"gain to the link error e {where}:"]
        for w, g in self.gains.items():
            out.append(f"  w = {w:g} rad/s: |e/tau_ext| = {abs(g['tau_ext']):.5g} rad/(N m) "
                       f"({np.degrees(np.angle(g['tau_ext'])):.4g} deg), |e/tau_f| = {abs(g['tau_f']):.5g} rad/(N m) "
                       f"({np.degrees(np.angle(g['tau_f'])):.4g} deg)")
        assumption = "the DOB's nominal assumption" if self.has_dob else "an ideal motor loop"
        for w in self.gains:
            out.append(f"  w = {w:g} rad/s with the motor tracking th_d exactly ({assumption}): "
                       f"|e/tau_ext| = {abs(ideal_motor_gain(self.scenario, w)):.5g} rad/(N m)")
        return out


def _gain_margin_text(m: dict) -> str:
    if not math.isfinite(m["w_gm"]):
        return "no phase crossover (gain margin infinite)"
    return f"gain margin {m['gm_db']:.4g} dB at {m['w_gm']:.5g} rad/s"


def _phase_margin_text(m: dict) -> str:
    if not math.isfinite(m["w_pm"]):
        return "no gain crossover (|L| never crosses 1; phase margin infinite)"
    return f"phase margin {m['pm_deg']:.4g} deg at {m['w_pm']:.5g} rad/s"


def _stability_margin_text(m: dict) -> str:
    if not math.isfinite(m["w_sm"]):
        return "stability margin (min |1 + L|) not found"
    return f"stability margin (min |1 + L|) {m['sm']:.4g} at {m['w_sm']:.5g} rad/s"


def _amplitude_text(a: "Analysis") -> str:
    if a.predicted_amplitude is None:
        return "unstable: no steady-state amplitude"
    if not has_sine_disturbance(a.scenario):
        return f"{a.predicted_amplitude:.5g} rad (no sine disturbance)"
    return f"{a.predicted_amplitude:.5g} rad"


def _margins(loop: control.StateSpace) -> dict:
    l_tf = -loop[0, 0]  # L = -th_d/th_d_in
    gm, pm, sm, w_gm, w_pm, w_sm = control.stability_margins(l_tf)
    gm_db = 20 * math.log10(gm) if np.isfinite(gm) and gm > 0 else float("inf")
    return {"gm_db": gm_db, "pm_deg": float(pm), "sm": float(sm), "w_gm": float(w_gm), "w_pm": float(w_pm),
            "w_sm": float(w_sm)}


def analyze(scenario: Scenario) -> Analysis:
    """Linearises ``scenario`` and computes poles, margins and disturbance gains; simulates nothing.
    (``flexjoint.analyze`` takes robots with n joints too: :mod:`flexjoint.linear_analysis`.)

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    Analysis
        ``stable`` (continuous model) and ``discrete_stable`` (sampled-data model at Ts) say
        whether the linearised closed loop is asymptotically stable.
    """
    one_link(scenario, "flexjoint.analysis.analyze (flexjoint.analyze takes both)")
    rest = equilibrium(scenario)
    sys = linearize(scenario)
    poles = np.linalg.eigvals(np.asarray(sys.A))
    stable = bool(np.all(poles.real < 0))
    dsys = linearize(scenario, discrete=True)
    radius = float(np.max(np.abs(np.linalg.eigvals(np.asarray(dsys.A)))))
    loop = motor_reference_loop(scenario)
    margins = _margins(loop)
    held, free = motor_dc_gains(scenario)
    gains = {w: {"tau_ext": gain(sys, "tau_ext", "e", w), "tau_f": gain(sys, "tau_f", "e", w)}
             for w in disturbance_frequencies(scenario)}
    discrete_stable = radius < 1.0
    amplitude = predicted_error_amplitude(scenario, sys) if stable and discrete_stable else None
    return Analysis(scenario, sys, poles, stable, radius, discrete_stable, margins, free, held, gains,
                    amplitude, rest["q"], rest)


def bode_plots(analysis: Analysis, path: str | Path) -> Path:
    """Writes a PNG: |e/tau_ext|, |e/tau_f| of the closed loop and L at the motor reference.

    Returns the path written.
    """
    from .plots import new_figure

    path = Path(path)
    w = np.logspace(-1, 4, 600)
    sys = analysis.closed_loop
    loop = motor_reference_loop(analysis.scenario)
    fig = new_figure(path, figsize=(11, 7))
    axes = fig.subplots(2, 2, sharex=True)
    for col, (label, resp) in enumerate([
        ("closed loop: e / tau_ext, e / tau_f", [("e/tau_ext", [gain(sys, "tau_ext", "e", x) for x in w]),
                                                 ("e/tau_f", [gain(sys, "tau_f", "e", x) for x in w])]),
        ("loop broken at th_d: L = -th_d/th_d_in", [("L", [-gain(loop, "th_d_in", "th_d", x) for x in w])]),
    ]):
        for name, h in resp:
            h = np.asarray(h)
            axes[0, col].loglog(w, np.abs(h), label=name)
            axes[1, col].semilogx(w, np.degrees(np.unwrap(np.angle(h))), label=name)
        axes[0, col].set_title(label)
        axes[0, col].legend()
        for wd in analysis.gains:
            for ax in axes[:, col]:
                ax.axvline(wd, color="grey", lw=0.8, ls=":")
        axes[1, col].set_xlabel("omega [rad/s]")
    axes[0, 0].set_ylabel("|G| [rad/(N m)]")
    axes[0, 1].set_ylabel("|L|")
    axes[1, 0].set_ylabel("phase [deg]")
    for ax in axes.flat:
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"{analysis.scenario.name}: linearised at q* = {analysis.operating_point:g} rad (ISMC off)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path
