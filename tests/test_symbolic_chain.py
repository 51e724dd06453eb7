"""The IDA-PBC matching of the vector form (docs/theory.md, "n joints", T-eqs. 70-71), checked
with sympy for two joints and a general symmetric inertia matrix M(q): in momentum coordinates
rows 1-3 of the matching equation hold for every M(q), and row 4 gives the one-link matched law
(T-eq. 15) joint by joint."""

import pytest

sp = pytest.importorskip("sympy")

N = 2


def diagonal(name: str) -> "sp.Matrix":
    return sp.diag(*sp.symbols(f"{name}1:{N + 1}", positive=True))


def vector(name: str) -> "sp.Matrix":
    return sp.Matrix(sp.symbols(f"{name}1:{N + 1}", real=True))


@pytest.fixture(scope="module")
def system():
    q, p, th, s, th_d = vector("q"), vector("p"), vector("th"), vector("s"), vector("thd")
    m11, m12, m22 = (sp.Function(name)(*q) for name in ("m11", "m12", "m22"))
    m = sp.Matrix([[m11, m12], [m12, m22]])
    k, d, b0, kp = diagonal("K"), diagonal("D"), diagonal("B0"), diagonal("Kp")
    r4 = sp.diag(*sp.symbols(f"r4_1:{N + 1}", real=True))
    r5 = sp.diag(*sp.symbols(f"r5_1:{N + 1}", real=True))
    m_inv = m.inv()
    kinetic = (p.T * m_inv * p)[0] / 2
    h_d = (kinetic + (s.T * b0.inv() * s)[0] / 2 + ((th - q).T * k * (th - q))[0] / 2
           + ((th - th_d).T * kp * (th - th_d))[0] / 2)
    x = [*q, *p, *th, *s]
    grad = sp.Matrix([sp.diff(h_d, v) for v in x])
    dq, dth = m_inv * p, b0.inv() * s
    tau = k * (th - q) + d * (dth - dq)
    # The open loop with u = 0 (T-eq. 3; gravity and tau_ext in d_u as for one link): q' = M^-1 p,
    # p' = -dT/dq + tau, th' = B0^-1 s, s' = -tau.
    dkinetic = sp.Matrix([sp.diff(kinetic, v) for v in q])
    f = sp.Matrix.vstack(dq, -dkinetic + tau, dth, -tau)
    eye, zero = sp.eye(N), sp.zeros(N)
    big_r4, big_r5 = r4 * b0**2, r5 * b0
    j_d = sp.Matrix(sp.BlockMatrix([[zero, eye, zero, zero], [-eye, zero, zero, d],
                                    [zero, zero, zero, eye + big_r5], [zero, -d, -eye - big_r5, zero]]))
    r_d = sp.Matrix(sp.BlockMatrix([[zero, zero, zero, zero], [zero, d, zero, zero],
                                    [zero, zero, zero, big_r5], [zero, zero, big_r5, big_r4]]))
    return dict(j_d=j_d, r_d=r_d, grad=grad, f=f, dq=dq, dth=dth, q=q, th=th, th_d=th_d,
                k=k, d=d, b0=b0, kp=kp, r4=r4, r5=r5)


def test_the_interconnection_is_skew_symmetric(system):
    assert system["j_d"] + system["j_d"].T == sp.zeros(4 * N)


def test_matching_rows_1_to_3_hold_for_every_inertia_matrix(system):
    closed = (system["j_d"] - system["r_d"]) * system["grad"]
    residual = (closed - system["f"])[: 3 * N, 0]
    assert sp.simplify(residual) == sp.zeros(3 * N, 1)


def test_row_4_is_the_one_link_matched_law_joint_by_joint(system):
    closed = (system["j_d"] - system["r_d"]) * system["grad"]
    # s' = -tau + u, so the input that makes row 4 hold is u = (row 4 of the closed loop) + tau.
    u = (closed - system["f"])[3 * N:, 0]
    g = system
    for i in range(N):
        d, b0, kp, k = g["d"][i, i], g["b0"][i, i], g["kp"][i, i], g["k"][i, i]
        r4, r5 = g["r4"][i, i], g["r5"][i, i]
        dq, dth = g["dq"][i], g["dth"][i]
        spring, error = g["th"][i] - g["q"][i], g["th"][i] - g["th_d"][i]
        t_eq_15 = (d - r4 * b0**2) * dth - 2 * d * dq - (1 + 2 * r5 * b0) * kp * error - 2 * r5 * b0 * k * spring
        assert sp.simplify(u[i] - t_eq_15) == 0, f"joint {i}"


def test_the_damping_is_positive_semidefinite_only_without_r5(system):
    """E4 carries over: with r5 = 0, R_d is diagonal (0, D, 0, r4 B0^2), positive semidefinite
    for r4 >= 0; with r5 != 0 each joint's motor block [[0, R5], [R5, R4]] has determinant -R5^2."""
    g = system
    r_d = g["r_d"].subs({g["r5"][i, i]: 0 for i in range(N)})
    zeros = [0] * N
    expected = [*zeros, *(g["d"][i, i] for i in range(N)), *zeros, *(g["r4"][i, i] * g["b0"][i, i] ** 2 for i in range(N))]
    assert r_d == sp.diag(*expected)
    for i in range(N):
        block = g["r_d"][[2 * N + i, 3 * N + i], [2 * N + i, 3 * N + i]]
        assert sp.simplify(block.det() + (g["r5"][i, i] * g["b0"][i, i]) ** 2) == 0
