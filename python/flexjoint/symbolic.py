"""The IDA-PBC derivation of the paper (eqs. 15-27), worked out symbolically with sympy.

Every object here is one step of ``docs/theory.md``, section "IDA-PBC derivation", and names
its equation: the port-Hamiltonian data (eqs. 4-5, 19, 24-26), the matching equation (eq. 15,
T-eq. 13), the control law it gives (eq. 17, T-eqs. 14-15), and the errata E3-E6 of the
printed paper next to the corrected step. The test suite calls these functions; users can
run the whole derivation with ``python -m flexjoint.symbolic``. It needs sympy, an extra:
``pip install 'flexjoint[symbolic]'``.

All symbols are scalars (one link). The state is x = (q, q', th, th') (eq. 5); ``th_d`` is the
motor reference, a constant for the derivation.
"""

from __future__ import annotations

from dataclasses import dataclass

try:
    import sympy as sp
except ImportError:
    raise ImportError("flexjoint.symbolic needs sympy, which flexjoint does not install by default: "
                      "pip install 'flexjoint[symbolic]'") from None

# --- symbols -------------------------------------------------------------------------------
q, dq, th, dth, th_d = sp.symbols("q dq th dth th_d", real=True)
M, D, K, B, B0, mgl = sp.symbols("M D K B B0 mgl", positive=True)
Kp = sp.Symbol("K_p", positive=True)
r4, r5 = sp.symbols("r4 r5", real=True)
Kp_prime, Kd, Kf = sp.symbols("Kp_prime K_d K_f", real=True)
s, w = sp.symbols("s omega", positive=True)

#: The state vector x = (q, q', th, th') (eq. 5).
X = sp.Matrix([q, dq, th, dth])


def joint_torque():
    """tau = K (th - q) + D (th' - q') (eq. 1)."""
    return K * (th - q) + D * (dth - dq)


def drift():
    """F(x) of the reduced plant (eq. 5 with the motor inertia B0 of eq. 3).

    Returns
    -------
    sympy.Matrix
        [q', tau/M, th', -tau/B0]; gravity and tau_ext are in d_u (eq. 5), not in F.
    """
    tau = joint_torque()
    return sp.Matrix([dq, tau / M, dth, -tau / B0])


def input_matrix():
    """G(x) = [0, 0, 0, 1/B0]^T (eq. 5)."""
    return sp.Matrix([0, 0, 0, 1 / B0])


def annihilator():
    """G^L of eq. 19: G^L G = 0, rows 1-3 of the identity."""
    return sp.diag(1, 1, 1, 0)


def desired_energy():
    """H_d = 1/2 M q'^2 + 1/2 B0 th'^2 + 1/2 K (th - q)^2 + 1/2 K_p (th - th_d)^2 (eqs. 24-25)."""
    return (M * dq**2 / 2 + B0 * dth**2 / 2 + K * (th - q) ** 2 / 2 + Kp * (th - th_d) ** 2 / 2)


def energy_gradient():
    """grad H_d = [-K (th - q), M q', K (th - q) + K_p (th - th_d), B0 th']^T (T-eq. 11)."""
    return sp.Matrix([sp.diff(desired_energy(), v) for v in X])


def interconnection():
    """J_d of eq. 26, as printed."""
    return sp.Matrix([
        [0, 1 / M, 0, 0],
        [-1 / M, 0, 0, D / (M * B0)],
        [0, 0, 0, 1 / B0 + r5],
        [0, -D / (M * B0), -1 / B0 - r5, 0],
    ])


def damping(corrected: bool = True):
    """R_d of eq. 26.

    Parameters
    ----------
    corrected : bool
        True: R_d(2,2) = M^-1 D M^-1 (erratum E3). False: M^-1 D as printed.
    """
    r22 = D / M**2 if corrected else D / M
    return sp.Matrix([
        [0, 0, 0, 0],
        [0, r22, 0, 0],
        [0, 0, 0, r5],
        [0, 0, r5, r4],
    ])


def matching_residual(corrected: bool = True):
    """G^L F - G^L (J_d - R_d) grad H_d: the matching PDE eq. 15 holds where this is zero (T-eq. 13).

    Returns
    -------
    sympy.Matrix
        4 x 1; row 4 is zero by construction of G^L, rows 1-3 are the three matching conditions.
    """
    gl = annihilator()
    res = gl * drift() - gl * (interconnection() - damping(corrected)) * energy_gradient()
    return sp.simplify(res)


def beta(corrected: bool = True):
    """beta(x) = (G^T G)^-1 G^T [(J_d - R_d) grad H_d - F] (eq. 17, T-eq. 14)."""
    g = input_matrix()
    target = (interconnection() - damping(corrected)) * energy_gradient() - drift()
    return sp.expand(sp.simplify(((g.T * g).inv() * g.T * target)[0, 0]))


def matched_law():
    """The law the core implements as ``law = "matched"`` (T-eq. 15).

    u0 = (D - r4 B0^2) th' - 2 D q' - (1 + 2 r5 B0) K_p (th - th_d) - 2 r5 B0 K (th - q).
    """
    return sp.expand((D - r4 * B0**2) * dth - 2 * D * dq - (1 + 2 * r5 * B0) * Kp * (th - th_d)
                     - 2 * r5 * B0 * K * (th - q))


def printed_law():
    """Eq. 27 as printed, in the design parameters: (-r4 B0^2 + D) th' + (1 - 2 r5) K_p (th - th_d) - 2 r5 K (th - q)."""
    return sp.expand((-r4 * B0**2 + D) * dth + (1 - 2 * r5) * Kp * (th - th_d) - 2 * r5 * K * (th - q))


def paper_gain_law():
    """Eq. 27 in the paper's gains: u0 = K_d th' + K_p' (th - th_d) + K_f (th - q) (the ``paper`` law)."""
    return Kd * dth + Kp_prime * (th - th_d) + Kf * (th - q)


#: The three corrections of erratum E5 that turn the printed eq. 27 into eq. 17 (T-eq. 16).
E5_CORRECTIONS = ("add -2 D q'", "r5 -> r5 B0", "sign of the K_p term: +K_p -> -K_p")


def corrected_printed_law(corrections=E5_CORRECTIONS):
    """Eq. 27 with some of the E5 corrections applied (T-eq. 16); all of them give T-eq. 15.

    Parameters
    ----------
    corrections : iterable of str
        A subset of :data:`E5_CORRECTIONS`.
    """
    corrections = set(corrections)
    unknown = corrections - set(E5_CORRECTIONS)
    if unknown:
        raise ValueError(f"corrections: unknown {sorted(unknown)}; allowed: {', '.join(E5_CORRECTIONS)}")
    rr = r5 * B0 if "r5 -> r5 B0" in corrections else r5
    one = -1 if "sign of the K_p term: +K_p -> -K_p" in corrections else 1
    law = (-r4 * B0**2 + D) * dth + (one - 2 * rr) * Kp * (th - th_d) - 2 * rr * K * (th - q)
    if "add -2 D q'" in corrections:
        law += -2 * D * dq
    return sp.expand(law)


def e5_difference():
    """beta - printed eq. 27 in closed form (T-eq. 16):
    -2 D q' - 2 K_p (th - th_d) - 2 r5 (B0 - 1) [K_p (th - th_d) + K (th - q)]."""
    return sp.expand(-2 * D * dq - 2 * Kp * (th - th_d)
                     - 2 * r5 * (B0 - 1) * (Kp * (th - th_d) + K * (th - q)))


def closed_loop_residual(corrected: bool = True):
    """F + G beta - (J_d - R_d) grad H_d: zero when beta achieves the target dynamics eq. 16."""
    x_dot = drift() + input_matrix() * beta(corrected)
    return sp.simplify(x_dot - (interconnection() - damping(corrected)) * energy_gradient())


def energy_rate(corrected: bool = True):
    """dH_d/dt along eq. 16: -grad H_d^T R_d grad H_d (eq. 18); J_d drops out (skew)."""
    grad = energy_gradient()
    x_dot = (interconnection() - damping(corrected)) * grad
    return sp.expand((grad.T * x_dot)[0, 0])


def damping_minors():
    """Leading and all principal minors of the corrected R_d (eq. 26, E3); PSD iff all >= 0."""
    rd = damping(True)
    n = rd.shape[0]
    from itertools import combinations

    minors = {}
    for k in range(1, n + 1):
        for idx in combinations(range(n), k):
            minors[idx] = sp.simplify(rd.extract(list(idx), list(idx)).det())
    return minors


def psd_set_r5():
    """The r5 for which every principal minor of R_d is >= 0, given r4 >= 0 (erratum E4).

    Returns
    -------
    sympy.Set
        ``{0}``: R_d is positive semidefinite exactly when r5 = 0.
    """
    r4n = sp.Symbol("r4", nonnegative=True)
    allowed = sp.S.Reals
    for minor in damping_minors().values():
        expr = minor.subs(r4, r4n)
        cond = sp.solveset(sp.Ge(expr, 0), r5, sp.S.Reals) if expr.has(r5) else (
            sp.S.Reals if sp.ask(sp.Q.nonnegative(expr)) is not False else sp.S.EmptySet)
        allowed = allowed.intersect(cond)
    return allowed


def reduced_motor():
    """Eq. 2 applied to the physical motor B th'' + tau = tau_m + tau_f (T-eq. 3, erratum E6).

    Returns
    -------
    sympy.Expr
        B0 th'' + tau - u - (B0/B) tau_f with th'' from the physical motor: identically zero.
    """
    u, tau, tau_f = sp.symbols("u tau tau_f", real=True)
    tau_m = B / B0 * u + (1 - B / B0) * tau  # eq. 2
    thdd = (tau_m + tau_f - tau) / B  # eq. 1, motor side
    return sp.simplify(B0 * thdd + tau - u - B0 / B * tau_f)


def plant_energy_rate():
    """dH/dt of the unforced plant (eq. 1, B, gravity mgl sin q): -D (th' - q')^2 (T-eq. 2)."""
    tau = joint_torque()
    h = M * dq**2 / 2 + B * dth**2 / 2 + K * (th - q) ** 2 / 2 + mgl * (1 - sp.cos(q))
    f = [dq, (tau - mgl * sp.sin(q)) / M, dth, -tau / B]
    return sp.simplify(sum(sp.diff(h, v) * fv for v, fv in zip(X, f)))


def link_loop_polynomial():
    """Nominal link loop with the DOB ideal: q/q_d for a step (q_d' = 0), T-eqs. 6-7.

    Returns
    -------
    (sympy.Expr, sympy.Expr)
        Numerator and denominator polynomials in s.
    """
    kp, kd = sp.symbols("k_p k_d", nonnegative=True)
    gn = (D * s + K) / (M * s**2 + D * s + K)  # eq. 6
    # q = G_n th_c, th_c = (1 + kp) q_d - (kp + kd s) q  (T-eq. 6)
    t = sp.simplify(gn * (1 + kp) / (1 + gn * (kp + kd * s)))
    num, den = sp.fraction(sp.together(t))
    return sp.expand(num), sp.expand(den)


def q_gn_inv(m: int):
    """Q(s) G_n^-1(s) both ways: w^m/(s+w)^m (M s^2+D s+K)/(D s+K) and the factored T-eq. 9b."""
    direct = w**m / (s + w) ** m * (M * s**2 + D * s + K) / (D * s + K)
    factored = (w / (s + w)) ** (m - 1) * w * (M * s**2 + D * s + K) / ((s + w) * (D * s + K))
    return direct, factored


def nominal_jacobian(law):
    """A of the nominal loop x' = F(x) + G u0(x) with th_d = 0 (eq. 16 when u0 = beta; T-eq. 16b).

    The port-Hamiltonian model of eqs. 4-5: reduced motor, no gravity, no disturbance. It is
    linear, so this Jacobian is the loop itself.
    """
    f = drift() + input_matrix() * law.subs(th_d, 0)
    return f.jacobian(X)


def nominal_poles(law, values: dict):
    """Eigenvalues of :func:`nominal_jacobian` for numeric ``values`` (symbol -> number)."""
    import numpy as np

    return np.linalg.eigvals(np.array(nominal_jacobian(law).subs(values), dtype=float))


@dataclass(frozen=True)
class PaperGains:
    """What the printed gains K_p', K_d, K_f mean for the design parameters (T-eq. 16)."""

    #: From eq. 27 as printed: r5 = -K_f/(2K), K_p = K_p'/(1 - 2 r5), r4 = (D - K_d)/B0^2.
    printed: dict
    #: From the corrected law T-eq. 15: r5 = -K_f/(2 B0 K), K_p = -K_p'/(1 + 2 r5 B0), same r4.
    corrected: dict


def paper_gains(kp_prime=-10.0, kd=-5.0, kf=-5.0, b0=0.11, d=1.232, k=100.0) -> PaperGains:
    """Solves the printed gains of Section IV for (K_p, r4, r5) under both laws.

    With the printed eq. 27, K_f = -5 gives r5 = 0.025 < 1/2, so K_p' = -10 forces K_p < 0,
    against eq. 25. Under the corrected law the same numbers give K_p > 0 but r5 > 0 (E4).
    """
    r4v = (d - kd) / b0**2
    r5p = -kf / (2 * k)
    r5c = -kf / (2 * b0 * k)
    return PaperGains(
        printed={"Kp": kp_prime / (1 - 2 * r5p), "r4": r4v, "r5": r5p},
        corrected={"Kp": -kp_prime / (1 + 2 * r5c * b0), "r4": r4v, "r5": r5c},
    )


def numeric_law(expr=None):
    """A numpy function ``f(q, dq, th, dth, th_d, M, D, K, B0, Kp, r4, r5)`` for ``expr`` (default: beta)."""
    expr = beta() if expr is None else expr
    return sp.lambdify((q, dq, th, dth, th_d, M, D, K, B0, Kp, r4, r5), expr, "numpy")


def report() -> str:
    """The derivation, step by step, as text (``python -m flexjoint.symbolic``)."""
    lines = []

    def show(title, value):
        lines.append(f"{title}:\n    {sp.sstr(value)}")

    show("grad H_d (T-eq. 11)", energy_gradient().T)
    show("J_d - R_d, corrected (T-eq. 12)", interconnection() - damping(True))
    show("matching residual, rows 1-3 of eq. 15, corrected R_d (T-eq. 13)", matching_residual(True).T)
    show("matching residual with R_d(2,2) = D/M as printed (E3)", matching_residual(False).T)
    show("J_d + J_d^T (skew-symmetry)", sp.simplify(interconnection() + interconnection().T))
    show("principal minors of R_d (E4)", {k: v for k, v in damping_minors().items() if v != 0})
    show("r5 for which R_d >= 0 (E4)", psd_set_r5())
    show("beta(x), eq. 17 (T-eq. 14)", sp.collect(beta(), [dth, dq, th, q]))
    show("beta - implemented matched law (T-eq. 15)", sp.simplify(beta() - matched_law()))
    diff = sp.expand(beta() - printed_law())
    closed_form = "-2 D q' - 2 K_p (th - th_d) - 2 r5 (B0 - 1) [K_p (th - th_d) + K (th - q)]"
    show("beta - printed eq. 27 (T-eq. 16, E5)", closed_form if sp.simplify(diff - e5_difference()) == 0 else diff)
    show("dH_d/dt along eq. 16 (eq. 18)", energy_rate())
    show("reduced motor residual (T-eq. 3, E6)", reduced_motor())
    g = paper_gains()
    show("printed gains under eq. 27 as printed", g.printed)
    show("printed gains under the corrected law", g.corrected)
    table = {M: 0.441, D: 1.232, K: 100.0, B0: 0.11}
    show("nominal loop poles, printed gains (T-eq. 16b)",
         nominal_poles(paper_gain_law(), {**table, Kp_prime: -10.0, Kd: -5.0, Kf: -5.0}).round(4))
    show("nominal loop poles, eq. 27 as printed with K_p > 0 (eq. 25), r5 = 0.025",
         nominal_poles(printed_law(), {**table, Kp: g.corrected["Kp"], r4: g.printed["r4"], r5: g.printed["r5"]}).round(4))
    return "\n".join(lines)


if __name__ == "__main__":
    print(report())
