"""Linear analysis of a robot with n joints: the closed loop linearised at its rest point, its
poles, its margins with every joint's loop closed (MIMO) and loop at a time, and the gains from
every joint's disturbances to every joint's error (docs/theory.md, "n joints: linear analysis",
T-eqs. 72-76).

The controller of each joint is linear with the ISMC off (link PD, DOB, IDA-PBC, inertia
reduction: the one-link blocks of :mod:`flexjoint.analysis`, built for that joint as a one-link
scenario, :func:`joint_one_link`). The chain is linearised exactly at rest: the velocity terms
C(q, q') q' are quadratic in q' and M(q*) q'' is all that remains of M(q) q'', so only gravity
adds a stiffness, its Jacobian G* = dg/dq(q*), full where the joints are coupled (T-eq. 72).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from . import _core
from .analysis import _build, _check_linear_scope, _steady, _zoh
from .chain import ChainScenario
from .chain_tables import joint_scenario, robot_of
from .errors import ScenarioError
from .scenario import Scenario, scenario_from_dict

#: Step of the central differences of g(q) [rad].
GRAVITY_STEP = 1e-6


def joint_one_link(chain: ChainScenario, joint: int) -> Scenario:
    """Joint ``joint``'s controller as a one-link scenario (T-eq. 69): the controller the chain
    runs for that joint (``chain_tables.joint_scenario``)."""
    raw = joint_scenario(chain.raw, joint)
    raw["name"] = f"{chain.name}.joints[{joint}]"
    return scenario_from_dict(raw)


@dataclass(frozen=True)
class JointController:
    """One joint's linear controller (ISMC off): x_c' = A x_c + B u (or x_c[k+1] = ...), outputs
    (tau_m, th_d) = C x_c + D u, with u = (q, q', th, th', q_d) of that joint."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray


def joint_controller(scenario: Scenario, discrete: bool) -> JointController:
    """The controller rows of the one-link closed loop (analysis._build), without its plant."""
    rows, outs, _, _, nx = _build(scenario.with_values({"controller.ismc.enabled": False}), discrete, None)
    inputs = [0, 1, 2, 3, nx]  # the measured state, then q_d
    filters = rows[4:nx]
    if np.any(filters[:, nx + 1:nx + 3]):
        raise AssertionError("a controller's filters read the disturbances")
    out = np.vstack([outs["tau_m"], outs["th_d"]])
    return JointController(filters[:, 4:nx], filters[:, inputs], out[:, 4:nx], out[:, inputs])


def dynamics_at(chain: ChainScenario, q: np.ndarray) -> dict:
    """M(q) and g(q) of the chain."""
    zero = [0.0] * chain.n_joints
    return _core.chain_dynamics(robot_of(chain.raw), list(q), zero, zero, zero)


def gravity_jacobian(chain: ChainScenario, q: np.ndarray) -> np.ndarray:
    """G = dg/dq at q by central differences (T-eq. 72): error of order h^2 g''' and
    1e-16 |g| / h, about 1e-10 relative at h = 1e-6 rad."""
    n = chain.n_joints
    out = np.empty((n, n))
    for k in range(n):
        step = np.zeros(n)
        step[k] = GRAVITY_STEP
        out[:, k] = (dynamics_at(chain, q + step)["g"] - dynamics_at(chain, q - step)["g"]) / (2 * GRAVITY_STEP)
    return out


def _transmissions(chain: ChainScenario) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K, D, B of every joint."""
    joints = robot_of(chain.raw)["joints"]
    return tuple(np.array([j[name] for j in joints], dtype=float) for name in ("K", "D", "B"))


#: Newton steps of the rest point, and its normwise backward error at convergence.
REST_STEPS, REST_TOLERANCE = 30, 1e-12


def _rest_equations(chain: ChainScenario, joints: list[Scenario], controllers: list[JointController]):
    """The rest equations of T-eq. 73 as lin z + const - (g(q), 0, ...) = 0, with z = (q, th,
    x_c of every joint): affine but for gravity. Rows: the links, the motors, the controllers."""
    n = chain.n_joints
    k, _, _ = _transmissions(chain)
    q_d = np.array([_steady(s, "reference.q_d") for s in joints])
    tau_f = np.array([_steady(s, "disturbance.tau_f") for s in joints])
    tau_ext = np.array([_steady(s, "disturbance.tau_ext") for s in joints])
    size = 2 * n + sum(c.a.shape[0] for c in controllers)
    lin, const = np.zeros((size, size)), np.zeros(size)
    start = 2 * n
    for j, c in enumerate(controllers):
        x = slice(start, start + c.a.shape[0])
        start = x.stop
        q, th = j, n + j  # columns; u = (q, q', th, th', q_d), the velocities 0 at rest
        lin[j, q], lin[j, th], const[j] = -k[j], k[j], tau_ext[j]  # link: K (th - q) + tau_ext = g(q)
        lin[n + j, x] = c.c[0]  # motor: tau_m + tau_f = K (th - q)
        lin[n + j, q] = c.d[0, 0] + k[j]
        lin[n + j, th] = c.d[0, 2] - k[j]
        const[n + j] = c.d[0, 4] * q_d[j] + tau_f[j]
        lin[x, x], lin[x, q], lin[x, th], const[x] = c.a, c.b[:, 0], c.b[:, 2], c.b[:, 4] * q_d[j]  # A x_c + B u = 0
    z0 = np.concatenate([q_d, q_d + (dynamics_at(chain, q_d)["g"] - tau_ext) / k, np.zeros(size - 2 * n)])
    return lin, const, q_d, z0


def rest_point(chain: ChainScenario, joints: list[Scenario], controllers: list[JointController]) -> dict:
    """The closed loop at rest for the steady references and disturbances (T-eq. 73): per
    joint, the link K (th - q) + tau_ext = g(q), the motor tau_m + tau_f = K (th - q), and the
    continuous controller's states at rest, A x_c + B u = 0 (the DOB fed the command is an
    integrator, which holds q = q_d), solved for (q, th, x_c).

    Newton's method on the exact Jacobian (lin - dg/dq in the link rows), each step solved
    with its rows and columns scaled to unit size: stiff controllers' realisations span 15
    orders of magnitude. Converged when every equation's residual is within REST_TOLERANCE of
    its size (its largest coefficient times the largest unknown, plus its constant and g)."""
    n = chain.n_joints
    lin, const, q_d, z = _rest_equations(chain, joints, controllers)
    size = np.max(np.abs(lin), axis=1)
    for _ in range(REST_STEPS):
        g = dynamics_at(chain, z[:n])["g"]
        r = lin @ z + const
        r[:n] -= g
        scale = size * np.max(np.abs(z)) + np.abs(const)
        scale[:n] += np.abs(g)
        if np.all(np.abs(r) <= REST_TOLERANCE * scale):
            break
        jac = lin.copy()
        jac[:n, :n] -= gravity_jacobian(chain, z[:n])
        rows = 1.0 / np.max(np.abs(jac), axis=1)
        cols = 1.0 / np.max(np.abs(jac * rows[:, None]), axis=0)
        try:
            z = z + cols * np.linalg.solve(jac * rows[:, None] * cols, -r * rows)
        except np.linalg.LinAlgError:  # a closed-loop pole at 0: no isolated rest point
            raise ScenarioError(f"{chain.name}: the closed loop's rest equations are singular (a pole at s = 0): "
                                "no isolated rest point") from None
    else:
        raise ScenarioError(f"{chain.name}: no rest point of the closed loop found near q_d "
                            f"(residual {np.max(np.abs(r) / scale):.3g} of its size after {REST_STEPS} Newton steps)")
    q, th, states = z[:n], z[n:2 * n], np.split(z[2 * n:], np.cumsum([c.a.shape[0] for c in controllers])[:-1])
    th_d = np.array([c.c[1] @ x + c.d[1] @ [q[j], 0.0, th[j], 0.0, q_d[j]]
                     for j, (c, x) in enumerate(zip(controllers, states))])
    return {"q": q, "th": th, "th_d": th_d, "e": q - q_d, "q_d": q_d}


def linear_plant(chain: ChainScenario, q: np.ndarray, friction: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The chain of eq. 1 (vector form) linearised at rest at q (T-eq. 72): states
    (q, q', th, th') joint by joint in blocks of n, inputs (tau_m, tau_f, tau_ext). ``friction``:
    each motor's friction slope at th' = 0 (T-eq. 43 linearised), added to its damping."""
    n = chain.n_joints
    k, d, b = (np.diag(v) for v in _transmissions(chain))
    motor_damping = d + np.diag(np.zeros(n) if friction is None else friction)
    at = dynamics_at(chain, q)
    m_inv = np.linalg.inv(at["M"])
    g = gravity_jacobian(chain, q)
    zero, one = np.zeros((n, n)), np.eye(n)
    b_inv = np.linalg.inv(b)
    a = np.block([[zero, one, zero, zero],
                  [-m_inv @ (g + k), -m_inv @ d, m_inv @ k, m_inv @ d],
                  [zero, zero, zero, one],
                  [b_inv @ k, b_inv @ d, -b_inv @ k, -b_inv @ motor_damping]])
    inputs = np.block([[zero, zero, zero], [zero, zero, m_inv], [zero, zero, zero], [b_inv, b_inv, zero]])
    return a, inputs


def _names(prefix: str, n: int) -> list[str]:
    return [f"{prefix}[{j}]" for j in range(n)]


def _assemble(chain: ChainScenario, controllers: list[JointController], a_p: np.ndarray, b_p: np.ndarray,
              dt: float, open_at_tau_m: bool) -> control.StateSpace:
    """The plant and the joints' controllers as one system. Closed: inputs q_d, tau_f, tau_ext
    (n each), outputs e, th_d, tau_m. Open at the motor torques (``open_at_tau_m``): input the
    torque fed to the plant, output -(the controllers' tau_m): the loop gain L (T-eq. 74)."""
    n = chain.n_joints
    sizes = [c.a.shape[0] for c in controllers]
    offsets = 4 * n + np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    nz = int(offsets[-1])
    a = np.zeros((nz, nz))
    a[:4 * n, :4 * n] = a_p
    b_ref = np.zeros((nz, n))
    c_tau, d_tau = np.zeros((n, nz)), np.zeros((n, n))  # tau_m = c_tau z + d_tau q_d
    c_th_d, d_th_d = np.zeros((n, nz)), np.zeros((n, n))
    for j, c in enumerate(controllers):
        meas = [j, n + j, 2 * n + j, 3 * n + j]  # q_j, q'_j, th_j, th'_j in the plant's state
        block = slice(offsets[j], offsets[j + 1])
        a[block, block] = c.a
        a[block, meas] += c.b[:, :4]
        b_ref[block, j] = c.b[:, 4]
        for row, (cc, dd) in enumerate([(c_tau, d_tau), (c_th_d, d_th_d)]):
            cc[j, block] = c.c[row]
            cc[j, meas] += c.d[row, :4]
            dd[j, j] = c.d[row, 4]
    b_tau = np.zeros((nz, n))
    b_tau[:4 * n] = b_p[:, :n]
    if open_at_tau_m:
        return control.ss(a, b_tau, -c_tau, np.zeros((n, n)), dt, inputs=_names("tau_m_in", n),
                          outputs=_names("L", n), name=f"{chain.name}: L at tau_m")
    b_dist = np.zeros((nz, 2 * n))
    b_dist[:4 * n] = b_p[:, n:]
    closed_a = a + b_tau @ c_tau
    b = np.hstack([b_ref + b_tau @ d_tau, b_dist])
    c_e = np.zeros((n, nz))
    c_e[:, :n] = np.eye(n)
    c = np.vstack([c_e, c_th_d, c_tau])
    d = np.zeros((3 * n, 3 * n))
    d[:n, :n] = -np.eye(n)
    d[n:2 * n, :n], d[2 * n:, :n] = d_th_d, d_tau
    return control.ss(closed_a, b, c, d, dt, inputs=_names("q_d", n) + _names("tau_f", n) + _names("tau_ext", n),
                      outputs=_names("e", n) + _names("th_d", n) + _names("tau_m", n), name=f"{chain.name} (linearised)")


@dataclass(frozen=True)
class LinearParts:
    """What every form of a robot's linearisation shares, built once: each joint's one-link
    scenario and continuous controller, the rest point (T-eq. 73) and the continuous plant
    there (T-eq. 72)."""

    joints: list
    controllers: list
    rest: dict
    plant: tuple


def linear_parts(chain: ChainScenario) -> LinearParts:
    joints = [joint_one_link(chain, j) for j in range(chain.n_joints)]
    controllers = [joint_controller(s, False) for s in joints]
    rest = rest_point(chain, joints, controllers)
    friction = np.array([_check_linear_scope(s)["friction_slope"] for s in joints])
    return LinearParts(joints, controllers, rest, linear_plant(chain, rest["q"], friction))


def linearize_chain(chain: ChainScenario, discrete: bool = False, open_at_tau_m: bool = False,
                    parts: LinearParts | None = None) -> control.StateSpace:
    """The robot's closed loop linearised at its rest point, ISMC off (T-eqs. 72-74): continuous
    (DOB filters as transfer functions), or ``discrete`` at Ts (plant by ZOH, the core's
    discretised filters, disturbances held per period). Signals are deviations from the rest
    point. ``parts``: the shared pieces, if already built (:func:`linear_parts`)."""
    parts = parts or linear_parts(chain)
    (a_p, b_p), controllers = parts.plant, parts.controllers
    if discrete:
        controllers = [joint_controller(s, True) for s in parts.joints]
        a_p, b_p = _zoh(a_p, b_p, chain.ts)
    return _assemble(chain, controllers, a_p, b_p, chain.ts if discrete else 0, open_at_tau_m)


def frequency_response(sys: control.StateSpace, omega: float) -> np.ndarray:
    """H at ``omega`` [rad/s]: C (s I - A)^-1 B + D with s = j omega, or e^{j omega Ts} sampled."""
    a, b, c, d = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    s = np.exp(1j * omega * sys.dt) if sys.isdtime(strict=True) else 1j * omega
    return c @ np.linalg.solve(s * np.eye(a.shape[0]) - a, b) + d


def block(sys: control.StateSpace, h: np.ndarray, inp: str, out: str) -> np.ndarray:
    """The (out[i], inp[j]) block of a frequency response ``h`` of ``sys``."""
    rows = [i for i, name in enumerate(sys.output_labels) if name.startswith(f"{out}[")]
    cols = [j for j, name in enumerate(sys.input_labels) if name.startswith(f"{inp}[")]
    return h[np.ix_(rows, cols)]


#: Frequencies of the margin search [rad/s].
MARGIN_GRID = np.logspace(-2, 4, 1500)


def mimo_margin(loop: control.StateSpace, grid: np.ndarray = MARGIN_GRID) -> dict:
    """The smallest singular value of the return difference I + L(j w) over ``grid`` (T-eq. 75):
    alpha, where, and the gain and phase changes that every joint's loop tolerates at once
    (independent per joint): gain in [1/(1 + alpha), 1/(1 - alpha)], phase +/- 2 asin(alpha/2)."""
    n = loop.ninputs
    sigma = np.array([np.linalg.svd(np.eye(n) + frequency_response(loop, w), compute_uv=False)[-1] for w in grid])
    i = int(np.argmin(sigma))
    alpha = float(sigma[i])
    upper = 1 / (1 - alpha) if alpha < 1 else math.inf
    return {"alpha": alpha, "w": float(grid[i]), "gain_low": 1 / (1 + alpha), "gain_high": upper,
            "phase_deg": math.degrees(2 * math.asin(min(alpha / 2, 1.0))), "sigma": sigma}


def loop_responses(loop: control.StateSpace, grid: np.ndarray) -> np.ndarray:
    """L at every frequency of ``grid``: shape (frequencies, n, n)."""
    return np.array([frequency_response(loop, w) for w in grid])


def one_loop(responses: np.ndarray, j: int) -> np.ndarray:
    """Joint j's loop gain with every other joint's loop closed (T-eq. 76), from L's responses:
    closing the others, u_o = -L_oo u_o - L_oj u_j, leaves L_jj - L_jo (I + L_oo)^-1 L_oj."""
    n = responses.shape[1]
    others = [k for k in range(n) if k != j]
    if not others:
        return responses[:, 0, 0]
    l_oo = responses[:, others][:, :, others]
    coupled = np.linalg.solve(np.eye(n - 1) + l_oo, responses[:, others, j][..., None])[..., 0]
    return responses[:, j, j] - np.einsum("fk,fk->f", responses[:, j, others], coupled)


def loop_at_a_time(chain: ChainScenario, loop: control.StateSpace, grid: np.ndarray = MARGIN_GRID) -> list[dict]:
    """Per joint j: the classical margins of its loop broken at tau_m[j] with every other joint's
    loop closed (T-eq. 76)."""
    out = []
    responses = loop_responses(loop, grid)
    for j in range(chain.n_joints):
        # From the frequency response on a dense grid: the polynomial form of a loop with tens
        # of states, which stability_margins would otherwise build, loses every digit.
        gm, pm, sm, w_gm, w_pm, w_sm = control.stability_margins(control.frd(one_loop(responses, j), grid))
        out.append({"gm_db": 20 * math.log10(gm) if np.isfinite(gm) and gm > 0 else math.inf, "pm_deg": float(pm),
                    "w_pm": float(w_pm), "sm": float(sm), "w_sm": float(w_sm)})
    return out


def sine_phasors(chain: ChainScenario, joints: list[Scenario] | None = None) -> dict[float, dict[str, np.ndarray]]:
    """Per frequency: each joint's tau_f and tau_ext sine terms as phasors a e^{j (phase - w t0)}
    (``joints``: the joints' one-link scenarios, if already built)."""
    joints = joints or [joint_one_link(chain, j) for j in range(chain.n_joints)]
    out: dict = {}
    for j, s in enumerate(joints):
        for inp in ("tau_f", "tau_ext"):
            for t in s.get(f"disturbance.{inp}"):
                if t["kind"] == "sine" and t["omega"] > 0:
                    at = out.setdefault(t["omega"], {"tau_f": np.zeros(chain.n_joints, complex),
                                                     "tau_ext": np.zeros(chain.n_joints, complex)})
                    at[inp][j] += t["amplitude"] * np.exp(1j * (t["phase"] - t["omega"] * t["t0"]))
    return out


def predicted_amplitudes(chain: ChainScenario, sys: control.StateSpace, phasors: dict | None = None) -> np.ndarray:
    """Steady amplitude of each joint's e under the scenario's sine disturbances, by
    superposition of phasors (``phasors``: :func:`sine_phasors`, if already built): exact for
    one frequency, an upper bound for several [rad]."""
    total = np.zeros(chain.n_joints)
    for w, phasors in (phasors if phasors is not None else sine_phasors(chain)).items():
        h = frequency_response(sys, w)
        total += np.abs(block(sys, h, "tau_f", "e") @ phasors["tau_f"] + block(sys, h, "tau_ext", "e") @ phasors["tau_ext"])
    return total


@dataclass
class ChainAnalysis:
    """What ``flexjoint analyze`` reports for a robot (see :func:`analyze_chain`)."""

    scenario: ChainScenario
    closed_loop: control.StateSpace
    loop: control.StateSpace
    poles: np.ndarray
    stable: bool
    discrete_radius: float
    discrete_stable: bool
    rest: dict
    mimo: dict
    per_joint: list
    gains: dict
    predicted_amplitude: np.ndarray | None

    def lines(self) -> list[str]:
        """The report as text lines, the stability verdict first."""
        s, r = self.scenario, self.rest
        fmt = lambda v, f=".6g": "[" + ", ".join(f"{x:{f}}" for x in v) + "]"
        out = [f"{s.name}: {s.n_joints} joints, closed loop linearised at rest, ISMC off: "
               + ("STABLE" if self.stable else "UNSTABLE")
               + f"; sampled at Ts = {s.ts:g} s: spectral radius {self.discrete_radius:.9f} "
               + ("(stable)" if self.discrete_stable else "(UNSTABLE)"),
               f"rest point (T-eq. 73): q = {fmt(r['q'])} rad, static error e = {fmt(r['e'], '.3g')} rad, "
               f"th = {fmt(r['th'])} rad",
               f"slowest closed-loop poles [1/s]: {', '.join(_pole_text(p) for p in _slowest(self.poles))}"]
        m = self.mimo
        out.append(f"every joint's loop broken at tau_m at once (T-eq. 75): min sigma(I + L) = {m['alpha']:.4g} at "
                   f"{m['w']:.4g} rad/s: each joint's gain may change within [{m['gain_low']:.3g}, {m['gain_high']:.3g}] "
                   f"or its phase by +/- {m['phase_deg']:.3g} deg, all at once")
        out.append("loop at a time, broken at tau_m[j], the others closed (T-eq. 76):")
        for j, p in enumerate(self.per_joint):
            gm = "inf" if not math.isfinite(p["gm_db"]) else f"{p['gm_db']:.4g} dB"
            pm = "inf" if not math.isfinite(p["w_pm"]) else f"{p['pm_deg']:.4g} deg at {p['w_pm']:.4g} rad/s"
            out.append(f"  joint {j}: gain margin {gm}, phase margin {pm}, min |1 + L| {p['sm']:.4g}")
        for w, g in self.gains.items():
            out.append(f"largest gain to a joint's error at w = {w:g} rad/s: |e[i]/tau_ext[k]| "
                       f"{np.max(np.abs(g['tau_ext'])):.4g}, |e[i]/tau_f[k]| {np.max(np.abs(g['tau_f'])):.4g} rad/(N m) "
                       f"(diagonal {fmt(np.abs(np.diag(g['tau_ext'])), '.4g')})")
        amplitude = ("unstable: no steady state" if self.predicted_amplitude is None
                     else fmt(self.predicted_amplitude, ".5g") + " rad")
        out.append(f"predicted steady-state amplitude of e per joint (no ISMC): {amplitude}")
        return out


def _slowest(poles: np.ndarray, count: int = 4) -> list[complex]:
    upper = [p for p in poles if p.imag >= -1e-9]
    return sorted(upper, key=lambda p: -p.real)[:count]


def _pole_text(p: complex) -> str:
    return f"{p.real:.5g}" + (f" +/- {p.imag:.5g}j" if p.imag > 1e-9 else "")


def analyze_chain(chain: ChainScenario) -> ChainAnalysis:
    """Linearises the robot's closed loop and computes its poles, margins and disturbance gains;
    simulates nothing. Motor friction enters by its slope at rest; a sensor's delay is refused
    (as in the one-link analysis), its noise and counts are not modelled."""
    parts = linear_parts(chain)
    sys = linearize_chain(chain, parts=parts)
    poles = np.linalg.eigvals(np.asarray(sys.A))
    stable = bool(np.all(poles.real < 0))
    dsys = linearize_chain(chain, discrete=True, parts=parts)
    radius = float(np.max(np.abs(np.linalg.eigvals(np.asarray(dsys.A)))))
    loop = linearize_chain(chain, open_at_tau_m=True, parts=parts)
    phasors = sine_phasors(chain, parts.joints)
    frequencies = sorted(phasors) or [5.0]
    gains = {}
    for w in frequencies:
        h = frequency_response(sys, w)
        gains[w] = {"tau_ext": block(sys, h, "tau_ext", "e"), "tau_f": block(sys, h, "tau_f", "e")}
    amplitude = predicted_amplitudes(chain, sys, phasors) if stable and radius < 1 else None
    return ChainAnalysis(chain, sys, loop, poles, stable, radius, radius < 1, parts.rest, mimo_margin(loop),
                         loop_at_a_time(chain, loop), gains, amplitude)


def chain_bode_plots(analysis: ChainAnalysis, path: str | Path) -> Path:
    """Writes a PNG: |e[j]/tau_ext[j]| per joint, the largest singular value of e/tau_ext, and the
    smallest singular value of I + L at the motor torques."""
    from .plots import finish_frequency_plot, new_figure

    path = Path(path)
    w = np.logspace(-1, 4, 400)
    sys, n = analysis.closed_loop, analysis.scenario.n_joints
    gains = np.array([block(sys, frequency_response(sys, x), "tau_ext", "e") for x in w])
    sigma = mimo_margin(analysis.loop, w)["sigma"]
    fig = new_figure(path, figsize=(11, 4))
    left, right = fig.subplots(1, 2)
    for j in range(n):
        left.loglog(w, np.abs(gains[:, j, j]), lw=1, label=f"e[{j}]/tau_ext[{j}]")
    left.loglog(w, [np.linalg.svd(g, compute_uv=False)[0] for g in gains], "k--", lw=1.2, label="sigma_max(e/tau_ext)")
    left.set_ylabel("gain [rad/(N m)]")
    left.set_title("closed loop: link error per disturbance")
    right.loglog(w, sigma, "k", lw=1.2, label="sigma_min(I + L)")
    right.axhline(1.0, color="grey", lw=0.8, ls=":")
    right.set_title("every loop broken at tau_m: return difference")
    for ax in (left, right):
        for wd in analysis.gains:
            ax.axvline(wd, color="grey", lw=0.8, ls=":")
    finish_frequency_plot(fig, (left, right), f"{analysis.scenario.name}: {n} joints linearised at rest (ISMC off)", path)
    return path
