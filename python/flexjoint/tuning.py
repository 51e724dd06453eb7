"""Gain tuning with a robustness certificate: ``flexjoint tune`` (docs/tuning.md).

The search: SciPy's ``differential_evolution`` (seeded, so the same seed gives the same gains)
over the gains marked free, in log scale, the DOB order as an integer. Every candidate is judged
on the sampled-data loop at Ts, linearised with the ISMC off (``analysis``), at the 2^5 corners
of a box of plant parameters around the nominal ones (the controller keeps its nominal model):

- objective (T-eq. 52): the worst corner's predicted steady-state error amplitude,
  sum over the scenario's sine disturbances of |amplitude| |e/d(e^{j w Ts})|;
- constraints, at every corner: every pole decays at least at ``decay`` 1/s (spectral radius
  <= exp(-decay Ts)); a disk margin (skew 0, T-eq. 53) of at least ``disk_margin`` with the loop
  broken at the motor input tau_m and at the motor reference th_d; with an actuator limit, the
  torque that the design sensor causes within one period (T-eq. 51) — one encoder count on each
  angle plus 3 standard deviations of the velocity noise — at most a fraction ``noise_share`` of
  tau_max.

A violated constraint costs 1e3 plus its size, so every feasible candidate beats every infeasible
one. The best candidates are then checked inside the box (a 3^5 grid), simulated nonlinearly at
every corner with the scenario's actuator limit and sensor on the batch engine, and the best one
that passes is certified by :mod:`flexjoint.certificate`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.optimize

from .analysis import _build, disturbance_frequencies, sine_terms
from .scenario import LAW_KEYS, Scenario, ScenarioError

#: The plant parameters of the box (physical, through ``mismatch.*``; the model stays nominal).
BOX_KEYS = ("M", "mgl", "K", "D", "B")
#: Search ranges of the gains that can be free: (low, high) of |value|, searched in log10; the
#: sign is the one the schema allows. ``controller.dob.order`` is an integer.
RANGES = {
    "controller.idapbc.Kp_prime": (1.0, 1e6),
    "controller.idapbc.Kd": (0.1, 1e4),
    "controller.idapbc.Kf": (1e-3, 1e4),
    "controller.idapbc.Kp": (1.0, 1e6),
    "controller.idapbc.r4": (1e-2, 1e6),
    "controller.link.kp": (1e-2, 100.0),
    "controller.link.kd": (1e-4, 1.0),
    "controller.dob.cutoff": (1.0, None),  # high: a tenth of the Nyquist frequency, set per scenario
    "controller.dob.order": (1, 4),
}
NEGATIVE = {"controller.idapbc.Kp_prime", "controller.idapbc.Kd", "controller.idapbc.Kf"}
#: Design sensor when the scenario's is ideal: 2^16-count encoders on q and th, 1e-2 rad/s std of
#: noise on both velocities. As (count q, std q', count th, std th') [rad, rad/s].
DESIGN_SENSOR = (2 * math.pi / 2**16, 1e-2, 2 * math.pi / 2**16, 1e-2)
INFEASIBLE = 1e3
#: A candidate passes the nonlinear corners if its worst RMS e is at most this times its worst
#: predicted amplitude (an amplitude is sqrt 2 times the RMS of its sine).
NONLINEAR_FACTOR = 10.0


class TuningFailed(RuntimeError):
    """No candidate of the search passed the verification."""


def design_sensor(scenario: Scenario) -> tuple:
    """(count q, std q', count th, std th') of the scenario's sensor for T-eq. 51, or
    :data:`DESIGN_SENSOR` if its sensor is ideal. An angle's error is its encoder count, or 3 std
    of its noise where that is larger."""
    noise = [scenario.get(f"sensor.noise_{k}") for k in ("q", "dq", "th", "dth")]
    counts = scenario.get("sensor.counts_per_rev")
    if not any(noise) and counts == 0:
        return DESIGN_SENSOR
    count = 2 * math.pi / counts if counts else 0.0
    return (max(count, 3 * noise[0]), noise[1], max(count, 3 * noise[2]), noise[3])


def default_free(scenario: Scenario) -> list[str]:
    """The motor law's gains, the link PD, the DOB's order and cut-off (where the DOB is on)."""
    law = scenario.get("controller.idapbc.law")
    gains = [f"controller.idapbc.{k}" for k in LAW_KEYS[law] if k != "r5"]  # r5 > 0 makes R_d indefinite (E4)
    free = gains + ["controller.link.kp", "controller.link.kd"]
    if scenario.get("controller.dob.enabled"):
        free += ["controller.dob.order", "controller.dob.cutoff"]
    return free


@dataclass(frozen=True)
class Settings:
    """What the tuner searches and requires (defaults: docs/tuning.md)."""

    free: tuple = ()
    box: float = 0.2
    decay: float = 1.0
    disk_margin: float = 0.5
    #: Robots only: the least multiloop disk margin, every joint's loop perturbed at once
    #: (T-eq. 78); 0 reports it without requiring it.
    multiloop_disk_margin: float = 0.0
    noise_share: float = 0.5
    seed: int = 0
    maxiter: int = 30
    popsize: int = 8
    candidates: int = 12
    frequencies: int = 120

    def check(self) -> None:
        """Refuses settings out of range, naming the setting."""
        rules = {"box": (0 < self.box < 1, "numbers in (0, 1)"), "decay": (self.decay >= 0, "numbers >= 0"),
                 "disk_margin": (0 <= self.disk_margin < 2, "numbers in [0, 2)"),
                 "multiloop_disk_margin": (0 <= self.multiloop_disk_margin < 2, "numbers in [0, 2)"),
                 "noise_share": (0 < self.noise_share <= 1, "numbers in (0, 1]"),
                 "maxiter": (self.maxiter >= 1, "integers >= 1"), "popsize": (self.popsize >= 1, "integers >= 1"),
                 "candidates": (self.candidates >= 1, "integers >= 1")}
        for name, (ok, allowed) in rules.items():
            if not ok:
                raise ScenarioError(f"tune: {name} = {getattr(self, name)!r}: allowed values are {allowed}")

    def as_dict(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def corners(box: float, spans: dict | None = None) -> list[dict]:
    """The 2^5 corners of the box: mismatch factors 1 +- box on M, mgl, K, D, B, or the
    (low, high) factors ``spans`` gives a key."""
    ends = [(spans or {}).get(k, (1 - box, 1 + box)) for k in BOX_KEYS]
    return [dict(zip(BOX_KEYS, f)) for f in itertools.product(*ends)]


def interior_grid(box: float) -> list[dict]:
    """A 3^5 grid over the box (its corners, face centres and centre)."""
    return [dict(zip(BOX_KEYS, f)) for f in itertools.product((1 - box, 1.0, 1 + box), repeat=len(BOX_KEYS))]


def at_corner(scenario: Scenario, factors: dict) -> Scenario:
    """The scenario with the physical plant scaled by ``factors`` (values already validated)."""
    return Scenario({**scenario.data, "mismatch": {**scenario.data["mismatch"], **factors}}, scenario.path)


# --- the linear judgement of one candidate at one plant -------------------------------------

@dataclass
class LinearCheck:
    """The sampled-data loop of one candidate at one plant (ISMC off)."""

    radius: float
    amplitude: float
    disk_margins: dict
    noise_tau_m: float

    def violation(self, settings: Settings, ts: float, tau_max: float | None) -> float:
        """How far the constraints are missed (0 when all hold)."""
        v = max(0.0, self.radius - math.exp(-settings.decay * ts)) / ts
        v += sum(max(0.0, settings.disk_margin - dm) for dm in self.disk_margins.values())
        if tau_max is not None:
            v += max(0.0, self.noise_tau_m - settings.noise_share * tau_max) / tau_max
        return v


def frequency_grid(ts: float, n: int) -> np.ndarray:
    """``n`` log-spaced frequencies [rad/s] from 0.1 rad/s to just below Nyquist, pi / ts."""
    return np.logspace(-1, math.log10(0.999 * math.pi / ts), n)


def _response(a, b, c, d, z: np.ndarray) -> np.ndarray:
    """c (zI - a)^-1 b + d at every z (SISO, b and c as vectors)."""
    eye = np.eye(a.shape[0])
    x = np.linalg.solve(z[:, None, None] * eye - a, np.broadcast_to(b, (len(z), len(b)))[..., None])[..., 0]
    return x @ c + d


def disk_margin(loop_gain: np.ndarray) -> float:
    """Balanced (skew 0) disk margin from L on a frequency grid: 1/max |S - 1/2|, S = 1/(1 + L)
    (T-eq. 53; python-control's ``disk_margins`` for SISO loops)."""
    return float(1.0 / np.max(np.abs(1.0 / (1.0 + loop_gain) - 0.5)))


def sines(scenario: Scenario) -> list[tuple[str, float, float]]:
    """The sine disturbance terms the objective weighs (:func:`analysis.sine_terms`); without any,
    a unit tau_ext at the default frequency."""
    return sine_terms(scenario) or [("tau_ext", 1.0, disturbance_frequencies(scenario)[0])]


def sensor_torque(feedthrough: np.ndarray, sensor: tuple) -> float:
    """T-eq. 51: the torque one period's sensor error can move, |c_q| Δ_q + |c_th| Δ_th (one count
    on each angle: a quantiser's error is not white, and a stiff law turns one count into a torque
    step) plus 3 sqrt((c_q' σ_q')^2 + (c_th' σ_th')^2) (white velocity noise)."""
    c = np.abs(feedthrough)
    count_q, std_dq, count_th, std_dth = sensor
    return float(c[0] * count_q + c[2] * count_th + 3 * math.hypot(c[1] * std_dq, c[3] * std_dth))


def linear_check(scenario: Scenario, noise: tuple, frequencies: np.ndarray) -> LinearCheck:
    """Spectral radius, predicted error amplitude, disk margins and noise torque (T-eqs. 51-53)."""
    ts = scenario.get("sim.Ts")
    rows, outs, _, _, nx = _build(scenario, True, None)
    a = rows[:, :nx]
    radius = float(np.max(np.abs(np.linalg.eigvals(a))))
    amplitude = 0.0
    for inp, amp, omega in sines(scenario):
        col = nx + ("q_d", "tau_f", "tau_ext").index(inp)
        g = _response(a, rows[:, col], outs["e"][:nx], outs["e"][col], np.array([np.exp(1j * omega * ts)]))
        amplitude += amp * float(abs(g[0]))
    z = np.exp(1j * frequencies * ts)
    margins = {}
    for at in ("tau_m", "th_d"):
        r, o, _, _, n = _build(scenario, True, at)
        sel = n + 3
        margins[at] = disk_margin(-_response(r[:, :n], r[:, sel], o[at][:n], o[at][sel], z)) if radius < 1 else 0.0
    noise_tau_m = sensor_torque(np.asarray(outs["tau_m"][:4]), noise)
    return LinearCheck(radius, amplitude if radius < 1 else math.inf, margins, noise_tau_m)


# --- the search -------------------------------------------------------------------------------

@dataclass
class Candidate:
    """One point of the search: its gains, score and worst corner."""

    values: dict
    score: float
    feasible: bool
    worst_amplitude: float


@dataclass
class Search:
    """What the search returns: the best candidates, best first, and how it ended."""

    candidates: list
    evaluations: int
    generations: int
    interrupted: bool
    settings: Settings
    problem: "Problem"
    #: The best feasible candidate after each generation where it changed, first to last: the
    #: search's path from its first feasible design to its best (chain_tuning walks it).
    path: list = field(default_factory=list)


class Problem:
    """The tuning problem of one scenario: encoding of the free gains and the penalised objective."""

    def __init__(self, scenario: Scenario, settings: Settings, spans: dict | None = None):
        self.scenario = scenario
        self.settings = settings
        self.free = list(settings.free) or default_free(scenario)
        unknown = [k for k in self.free if k not in RANGES]
        if unknown:
            raise ScenarioError(f"tune: {unknown[0]} cannot be tuned; allowed free keys are {', '.join(RANGES)}")
        law = scenario.get("controller.idapbc.law")
        other = [k for k in self.free if k.startswith("controller.idapbc.") and k.rpartition(".")[2] not in LAW_KEYS[law]]
        if other:
            raise ScenarioError(f"tune: {other[0]} is not a gain of law {law!r}")
        self.ts = scenario.get("sim.Ts")
        self.tau_max = scenario.get("actuator.tau_max")
        self.noise = design_sensor(scenario)
        self.spans = spans or {}
        self.corners = corners(settings.box, spans)
        self.frequencies = frequency_grid(self.ts, settings.frequencies)
        self.evaluations = 0
        self.best: list[Candidate] = []

    def bounds(self) -> list[tuple[float, float]]:
        out = []
        for key in self.free:
            lo, hi = RANGES[key]
            if key == "controller.dob.cutoff":
                hi = 0.1 * math.pi / self.ts
            out.append((lo, hi) if key == "controller.dob.order" else (math.log10(lo), math.log10(hi)))
        return out

    def integrality(self) -> list[bool]:
        return [key == "controller.dob.order" for key in self.free]

    def decode(self, x: np.ndarray) -> dict:
        values = {}
        for key, v in zip(self.free, x):
            if key == "controller.dob.order":
                values[key] = int(round(v))
            else:
                values[key] = -(10.0**v) if key in NEGATIVE else 10.0**v
        return values

    def encode(self, values: dict) -> np.ndarray | None:
        """The search coordinates of ``values`` (None if one lies outside the ranges)."""
        x = []
        for key, (lo, hi) in zip(self.free, self.bounds()):
            v = values[key]
            c = float(v) if key == "controller.dob.order" else (math.log10(abs(v)) if v != 0 else -math.inf)
            if not lo <= c <= hi:
                return None
            x.append(c)
        return np.array(x)

    def judge(self, values: dict, grid: list[dict] | None = None) -> tuple[float, bool, float, list]:
        """(score, feasible, worst amplitude, checks per plant) of ``values`` over the corners (or ``grid``)."""
        candidate = self.scenario.with_values(values)
        worst, violation, checks = 0.0, 0.0, []
        for factors in grid or self.corners:
            check = linear_check(at_corner(candidate, factors), self.noise, self.frequencies)
            checks.append((factors, check))
            worst = max(worst, check.amplitude)
            violation += check.violation(self.settings, self.ts, self.tau_max)
            if check.radius >= 1:  # unstable: the other corners cannot make it better
                break
        feasible = violation == 0.0 and math.isfinite(worst)
        score = math.log10(worst) if feasible else INFEASIBLE + violation
        return score, feasible, worst, checks

    def objective(self, x: np.ndarray) -> float:
        self.evaluations += 1
        values = self.decode(x)
        try:
            score, feasible, worst, _ = self.judge(values)
        except (ScenarioError, np.linalg.LinAlgError, ValueError):
            return 2 * INFEASIBLE
        self._remember(Candidate(values, score, feasible, worst))
        return score

    def _remember(self, c: Candidate) -> None:
        """Keeps the best distinct candidates seen, best first."""
        if any(b.values == c.values for b in self.best):
            return
        self.best.append(c)
        self.best.sort(key=lambda b: b.score)
        del self.best[4 * self.settings.candidates:]


def search(scenario: Scenario, settings: Settings, progress=None, spans: dict | None = None) -> Search:
    """Runs the seeded differential evolution; Ctrl-C stops it and keeps the best so far.

    ``progress(generation, maxiter, best_score)`` is called once per generation; ``spans``
    widens the box of some keys (:func:`corners`).
    """
    settings.check()
    problem = Problem(scenario, settings, spans)
    generation, path = [0], []

    def callback(intermediate_result):
        generation[0] += 1
        best = problem.best[0] if problem.best else None
        if best is not None and best.feasible and (not path or path[-1].values != best.values):
            path.append(best)
        if progress:
            progress(generation[0], settings.maxiter, best)

    start = problem.encode({k: scenario.get(k) for k in problem.free})
    interrupted = False
    try:
        scipy.optimize.differential_evolution(
            problem.objective, problem.bounds(), seed=settings.seed, maxiter=settings.maxiter,
            popsize=settings.popsize, integrality=problem.integrality(), polish=False, tol=1e-6,
            mutation=(0.5, 1.0), recombination=0.7, init="latinhypercube", x0=start, callback=callback,
            updating="immediate", workers=1)
    except KeyboardInterrupt:
        interrupted = True
    if not problem.best:
        raise KeyboardInterrupt("tune: interrupted before any candidate was judged")
    return Search(problem.best, problem.evaluations, generation[0], interrupted, settings, problem, path)
