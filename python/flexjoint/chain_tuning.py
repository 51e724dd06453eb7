"""Gain tuning for a robot with n joints: ``flexjoint tune`` of a chain scenario (docs/tuning.md,
"Robots with n joints").

Each joint is designed on its own and the robot is certified whole:

1. **Per joint, the one-link tuner** (:func:`tuning.search`) on the joint's one-link scenario
   (:func:`chain_analysis.joint_one_link`: the nominal model M_ii(q(0)), K, D, B, the joint's
   disturbances and starting gains) over that joint's box of M, mgl, K, D, B. It is the split the
   controller makes: each joint's DOB takes gravity and the other joints' coupling into its
   lumped disturbance (docs/theory.md, "n joints"). It costs n one-link searches, where a joint
   search would move n times the gains on a model n times larger. The box's M reaches down to
   the inertia the joint sees with every other joint free, 1/(M^-1)_ii (T-eq. 79): the other
   joints' loops hold them somewhere between free and locked (M_ii).
2. **The robot, at the 2^4 corners of its box** (every joint's K, D, B and every link's mass
   scaled by a common factor 1 +- box; the controllers keep their nominal models): the
   sampled-data loop linearised at rest with the ISMC off (T-eqs. 72-74) must decay at
   ``decay`` and leave every joint's loop, broken at its tau_m with the other loops closed, a
   disk margin of at least ``disk_margin`` (T-eqs. 53, 76), and a multiloop disk margin
   (T-eq. 78) of at least ``multiloop_disk_margin`` (default 0: reported only). Nonlinear runs
   at the corners, on the chain batch engine, with every joint's reference held at its steady
   value (the rest point the linear check describes), must stay bounded with every joint's RMS
   e within :data:`tuning.NONLINEAR_FACTOR` of its predicted amplitude; with the scenario's
   reference they must stay bounded.
3. **The set the robot tracks best.** The sets checked are the joints' candidates rank by rank
   (every joint's best, then every joint's second, ...) and the joints' search paths step by
   step (every joint's first feasible design, ..., every joint's best: from gentle to stiff).
   Of the sets that pass 2, the one with the least worst RMS e under the scenario's reference
   is certified, with a Monte Carlo study over the box (each joint's K, D, B and mass drawn on
   its own). The one-link searches cannot see the coupling a moving reference brings (the
   stiffest per-joint designs are not the robot's best), and the robot's runs can.

The DOB's order is not searched: the joints of a robot share one composition.
"""

from __future__ import annotations

import copy
import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from . import tuning
from .analysis import reference_value
from .batch import simulate_batch
from .chain import ChainScenario
from .chain_analysis import (block, frequency_response, joint_one_link, linear_parts, linearize_chain, loop_responses,
                             one_loop, predicted_amplitudes, sine_phasors)
from .chain_batch import _frozen_models
from .chain_tables import start_inertia
from .errors import ScenarioError
from .montecarlo import montecarlo
from .scenario import Scenario

#: The robot's box: per joint K, D, B and the link's mass, each scaled by one factor for all joints.
CHAIN_BOX_KEYS = ("mass", "K", "D", "B")
#: A key the joints cannot take apart: it is part of the composition they share.
SHARED_ONLY = ("controller.dob.order",)


def joint_free(joint: Scenario, settings: tuning.Settings) -> tuple:
    """The keys searched for one joint: ``settings.free``, or the one-link default without the
    DOB's order; refuses a shared-only key by name."""
    shared = [k for k in settings.free if k in SHARED_ONLY]
    if shared:
        raise ScenarioError(f"tune: {shared[0]} cannot be tuned for a robot: its joints share one composition "
                            "(blocks, laws, the DOB's order); allowed free keys are "
                            + ", ".join(k for k in tuning.RANGES if k not in SHARED_ONLY))
    return tuple(settings.free) or tuple(k for k in tuning.default_free(joint) if k not in SHARED_ONLY)


def inertia_spans(chain: ChainScenario, box: float) -> list[tuple[float, float]]:
    """Per joint, the (low, high) factors of its one-link M: from the inertia it sees with every
    other joint free, 1/(M^-1)_ii, to M_ii, with the box beyond both (T-eq. 79), at q(0)."""
    m = np.asarray(start_inertia(chain.raw))
    free = 1.0 / np.diag(np.linalg.inv(m)) / np.diag(m)
    return [(float(f) * (1 - box), 1 + box) for f in free]


def chain_corners(box: float) -> list[dict]:
    """The 2^4 corners of the robot's box: factors 1 +- box on every joint's mass, K, D, B."""
    return [dict(zip(CHAIN_BOX_KEYS, f)) for f in itertools.product((1 - box, 1 + box), repeat=len(CHAIN_BOX_KEYS))]


def at_chain_corner(chain: ChainScenario, factors: dict) -> ChainScenario:
    """The robot with every joint's mass, K, D, B scaled by ``factors``; the controllers keep
    the nominal models (``joints[i].model``, as a chain batch holds them)."""
    raw = _frozen_models(chain)
    for joint in raw["joints"]:
        for key, factor in factors.items():
            joint[key] = joint.get(key, 0.0) * factor  # D may be left out: 0
    return ChainScenario.from_dict(raw, chain.path)


def joint_values(candidates: list[tuning.Candidate]) -> dict:
    """One candidate per joint as the robot's keys, ``joints[i].<key>``."""
    return {f"joints[{i}].{key}": value for i, c in enumerate(candidates) for key, value in c.values.items()}


# --- the linear judgement of the robot at one plant -------------------------------------------

@dataclass
class ChainCheck:
    """The robot's sampled-data loop at one plant (ISMC off)."""

    radius: float
    amplitudes: np.ndarray
    disk_margins: np.ndarray
    multiloop_disk_margin: float

    def violation(self, settings: tuning.Settings, ts: float) -> float:
        """How far the constraints are missed (0 when all hold)."""
        v = max(0.0, self.radius - math.exp(-settings.decay * ts)) / ts
        v += max(0.0, settings.multiloop_disk_margin - self.multiloop_disk_margin)
        return v + float(np.sum(np.maximum(0.0, settings.disk_margin - self.disk_margins)))

    def as_dict(self) -> dict:
        return {"spectral_radius": self.radius, "amplitudes": self.amplitudes.tolist(),
                "disk_margins_tau_m": self.disk_margins.tolist(), "multiloop_disk_margin": self.multiloop_disk_margin}


def multiloop_disk_margin(responses: np.ndarray) -> float:
    """T-eq. 78: 1 / max over the grid of sigma_max(S - I/2), S = (I + L)^-1: every joint's loop
    may take a disk perturbation of this size at once (a bound: the perturbations may couple)."""
    n = responses.shape[1]
    s = np.linalg.inv(np.eye(n) + responses)
    return float(1.0 / np.max(np.linalg.norm(s - 0.5 * np.eye(n), ord=2, axis=(1, 2))))


def chain_check(chain: ChainScenario, frequencies: np.ndarray) -> ChainCheck:
    """Spectral radius, predicted amplitudes per joint and disk margins of the sampled loop."""
    parts = linear_parts(chain)
    closed = linearize_chain(chain, discrete=True, parts=parts)
    radius = float(np.max(np.abs(np.linalg.eigvals(np.asarray(closed.A)))))
    n = chain.n_joints
    if radius >= 1:
        return ChainCheck(radius, np.full(n, math.inf), np.zeros(n), 0.0)
    responses = loop_responses(linearize_chain(chain, discrete=True, open_at_tau_m=True, parts=parts), frequencies)
    margins = np.array([tuning.disk_margin(one_loop(responses, j)) for j in range(n)])
    amplitudes = predicted_amplitudes(chain, closed, sine_phasors(chain, parts.joints))
    return ChainCheck(radius, amplitudes, margins, multiloop_disk_margin(responses))


def corner_checks(chain: ChainScenario, settings: tuning.Settings, frequencies: np.ndarray) -> list:
    """(factors, check) at every corner of the robot's box, stopping at the first unstable one."""
    out = []
    for factors in chain_corners(settings.box):
        check = chain_check(at_chain_corner(chain, factors), frequencies)
        out.append((factors, check))
        if check.radius >= 1:
            break
    return out


def nonlinear_corners(chain: ChainScenario, box: float) -> dict:
    """The nonlinear runs at the corners of the robot's box (the scenario's reference, actuator
    limit and sensor), on the chain batch engine."""
    rows = chain_corners(box)
    batch = simulate_batch([at_chain_corner(chain, f) for f in rows], progress=False)
    n = chain.n_joints
    rms = np.column_stack([batch[f"rms_e[{j}]"] for j in range(n)])
    peak = np.column_stack([batch[f"peak_tau_m[{j}]"] for j in range(n)])
    bounded = bool(np.all(batch.completed & ~batch["diverged"]))
    return {"bounded": bounded, "worst_rms_e": np.nanmax(rms, axis=0).tolist() if bounded else [math.inf] * n,
            "worst_peak_tau_m": np.nanmax(peak, axis=0).tolist(),
            "corners": [{"factors": f, "rms_e": r.tolist()} for f, r in zip(rows, rms)]}


# --- the search and the choice ------------------------------------------------------------------

@dataclass
class ChainSearch:
    """The joints' searches, in joint order, and the settings they ran with; ``checks_interrupted``
    when Ctrl-C stopped the robot's checks of their sets (:func:`choose`)."""

    joints: list
    settings: tuning.Settings
    checks_interrupted: bool = False

    @property
    def interrupted(self) -> bool:
        return self.checks_interrupted or any(s.interrupted for s in self.joints)


def search_joints(chain: ChainScenario, settings: tuning.Settings, say) -> ChainSearch:
    """The one-link search of every joint; Ctrl-C stops the joint being searched and skips the
    rest, which keep their starting gains."""
    settings.check()
    searches = []
    spans = inertia_spans(chain, settings.box)
    for j in range(chain.n_joints):
        joint = joint_one_link(chain, j)
        joint_settings = replace(settings, free=joint_free(joint, settings))

        def per_generation(g, n, best, j=j):
            if best is not None:
                say(f"joint {j}: generation {g}/{n}: best worst-corner amplitude {best.worst_amplitude:.4g} rad"
                    + ("" if best.feasible else " (no candidate meets the constraints yet)"))

        if searches and searches[-1].interrupted:
            searches.append(_unsearched(joint, joint_settings, {"M": spans[j]}))
            continue
        searches.append(tuning.search(joint, joint_settings, per_generation, {"M": spans[j]}))
    return ChainSearch(searches, settings)


def _unsearched(joint, settings: tuning.Settings, spans: dict) -> tuning.Search:
    """A joint the search did not reach: its starting gains, judged, as its only candidate."""
    problem = tuning.Problem(joint, settings, spans)
    values = {k: joint.get(k) for k in problem.free}
    score, feasible, worst, _ = problem.judge(values)
    return tuning.Search([tuning.Candidate(values, score, feasible, worst)], 1, 0, True, settings, problem)


def ranked_sets(search: ChainSearch) -> list[list[tuning.Candidate]]:
    """The joints' feasible candidates, rank by rank: set r takes every joint's r-th best (its
    last one where it has fewer; an unsearched joint's, its start). TuningFailed naming a joint with none."""
    # A joint that Ctrl-C left unsearched keeps its starting gains, feasible or not.
    feasible = [[c for c in s.candidates if c.feasible or s.generations == 0][:search.settings.candidates]
                for s in search.joints]
    for j, found in enumerate(feasible):
        if not found:
            raise tuning.TuningFailed(f"joints[{j}]: no candidate met the one-link constraints; widen the free gains "
                                      "or relax --disk-margin/--decay")
    return [[found[min(r, len(found) - 1)] for found in feasible] for r in range(max(map(len, feasible)))]


def path_sets(search: ChainSearch) -> list[list[tuning.Candidate]]:
    """The joints' search paths, step by step: set g takes every joint's g-th best so far
    (tuning.Search.path; its last one where the path is shorter, an unsearched joint's start).
    The first set is every joint's first feasible design, the last its best."""
    paths = [s.path or s.candidates[:1] for s in search.joints]
    return [[path[min(g, len(path) - 1)] for path in paths] for g in range(max(map(len, paths)))]


def candidate_sets(search: ChainSearch) -> list[tuple[str, list[tuning.Candidate]]]:
    """(label, set) of every distinct set the robot is checked with: rank by rank, then along
    the search paths."""
    out, seen = [], []
    labelled = [(f"rank {r + 1}", c) for r, c in enumerate(ranked_sets(search))]
    labelled += [(f"path step {g + 1}", c) for g, c in enumerate(path_sets(search))]
    for label, candidates in labelled:
        values = joint_values(candidates)
        if values not in seen:
            seen.append(values)
            out.append((label, candidates))
    return out


def steady_references(chain: ChainScenario) -> dict:
    """Every joint's reference held at its steady value, as the robot's keys: the rest point the
    linear check and its predicted amplitudes describe (T-eq. 73). The gains do not move it."""
    return {f"joints[{j}].reference.q_d": reference_value(joint_one_link(chain, j)) for j in range(chain.n_joints)}


@dataclass
class SetJudgement:
    """One set of the joints' candidates on the robot: its linear corners and, where they pass,
    its nonlinear corners with the reference held (``held``) and with the scenario's (``moving``);
    ``failure`` says which check it failed ("" if none)."""

    label: str
    candidates: list
    scenario: ChainScenario
    corners: list
    held: dict | None = None
    moving: dict | None = None
    failure: str = ""

    @property
    def passed(self) -> bool:
        return not self.failure

    @property
    def score(self) -> float:
        """The worst joint's worst RMS e with the scenario's reference [rad]."""
        return max(self.moving["worst_rms_e"]) if self.moving else math.inf

    def verdict(self) -> str:
        """One line for the log."""
        if not self.passed:
            return f"joints' candidates of {self.label}: {self.failure}"
        return (f"joints' candidates of {self.label}: robot's linear corners pass, reference held within "
                f"{tuning.NONLINEAR_FACTOR:g} x prediction (worst RMS e {max(self.held['worst_rms_e']):.3g} rad), "
                f"scenario's reference: worst RMS e {self.score:.3g} rad")


def _linear_failure(corners: list, settings: tuning.Settings, ts: float) -> str:
    if len(corners) == 2 ** len(CHAIN_BOX_KEYS) and all(c.violation(settings, ts) == 0 for _, c in corners):
        return ""
    return (f"robot's linear corners fail (spectral radius {max(c.radius for _, c in corners):.6g}, "
            f"least disk margin {min(float(np.min(c.disk_margins)) for _, c in corners):.3g}, "
            f"least multiloop disk margin {min(c.multiloop_disk_margin for _, c in corners):.3g})")


def _held_failure(held: dict, predicted: np.ndarray) -> str:
    if not held["bounded"]:
        return "reference held: nonlinear corners NOT bounded"
    far = np.flatnonzero(np.asarray(held["worst_rms_e"]) > tuning.NONLINEAR_FACTOR * predicted)
    if not far.size:
        return ""
    return (f"reference held: joints {', '.join(map(str, far))} RMS e above {tuning.NONLINEAR_FACTOR:g} x their "
            f"predicted amplitude (worst {max(held['worst_rms_e']):.3g} rad, predicted {np.max(predicted):.3g} rad)")


def judge_set(chain: ChainScenario, label: str, candidates: list, settings: tuning.Settings,
              frequencies: np.ndarray, steady: dict) -> SetJudgement:
    """The robot's checks of one set, each only if the one before passed: linear corners
    (stability, each joint's disk margin, the multiloop margin where required); nonlinear corners with the reference held, each joint
    within NONLINEAR_FACTOR of its predicted amplitude; with the scenario's reference, bounded.
    ``steady``: the chain's :func:`steady_references` (the same for every set: computed once)."""
    tuned = chain.with_values(joint_values(candidates))
    try:
        corners = corner_checks(tuned, settings, frequencies)
    except (ScenarioError, np.linalg.LinAlgError) as e:  # no rest point: the set cannot be certified
        return SetJudgement(label, candidates, tuned, [], failure=f"robot's linear corners fail ({e})")
    judged = SetJudgement(label, candidates, tuned, corners, failure=_linear_failure(corners, settings, chain.ts))
    if judged.failure:
        return judged
    judged.held = nonlinear_corners(tuned.with_values(steady), settings.box)
    judged.failure = _held_failure(judged.held, np.max([c.amplitudes for _, c in corners], axis=0))
    if not judged.failure:
        judged.moving = nonlinear_corners(tuned, settings.box)
        judged.failure = "" if judged.moving["bounded"] else "scenario's reference: nonlinear corners NOT bounded"
    return judged


def choose(chain: ChainScenario, search: ChainSearch, say) -> SetJudgement | None:
    """Of the sets that pass the robot's checks (:func:`judge_set`), the one with the least worst
    RMS e under the scenario's reference (None if none passes). Ctrl-C stops the checks and
    chooses among the sets checked so far."""
    frequencies = tuning.frequency_grid(chain.ts, search.settings.frequencies)
    steady = steady_references(chain)  # the same for every set
    passed = []
    try:
        for label, candidates in candidate_sets(search):
            judged = judge_set(chain, label, candidates, search.settings, frequencies, steady)
            say(judged.verdict())
            if judged.passed:
                passed.append(judged)
    except KeyboardInterrupt:
        search.checks_interrupted = True
        say(f"interrupted: choosing among the {len(passed)} sets that passed so far")
    return min(passed, key=lambda j: j.score) if passed else None


def _box_study(chain: ChainScenario, box: float, n: int, seed: int) -> dict:
    """Monte Carlo over the box: every joint's K, D, B and mass drawn on its own, uniform."""
    vary = [{"key": f"joints[{j}].{k}", "dist": "uniform", "fraction": box}
            for j in range(chain.n_joints) for k in CHAIN_BOX_KEYS]
    raw = copy.deepcopy(chain.raw)
    raw.setdefault("montecarlo", {})["vary"] = vary
    return montecarlo(ChainScenario.from_dict(raw, chain.path), n, seed, progress=False).summary()


def certificate_of(chain: ChainScenario, search: ChainSearch, choice: SetJudgement, mc_runs: int) -> dict:
    """The robot's certificate (docs/tuning.md, "Robots with n joints")."""
    settings, ts = search.settings, chain.ts
    frequencies = tuning.frequency_grid(ts, settings.frequencies)
    checks = [c for _, c in choice.corners]
    per_joint_worst = np.max([c.amplitudes for c in checks], axis=0)
    joints = []
    for j, (s, c) in enumerate(zip(search.joints, choice.candidates)):
        joints.append({"free": list(s.problem.free), "gains": c.values,
                       "start_gains": {k: s.problem.scenario.get(k) for k in s.problem.free},
                       "one_link": {"worst_amplitude": c.worst_amplitude, "M_factors": list(s.problem.spans["M"]),
                                    "evaluations": s.evaluations,
                                    "generations": s.generations, "interrupted": s.interrupted}})
    return {
        "scenario": chain.name,
        "n_joints": chain.n_joints,
        "gains": joint_values(choice.candidates),
        "joints": joints,
        "objective": {"definition": "per joint: the one-link tuner's worst corner (T-eq. 52); the robot's predicted "
                                    "amplitude of each joint's e, sum of phasors, worst corner of its box, ISMC off",
                      "worst_amplitude": float(np.max(per_joint_worst)), "per_joint": per_joint_worst.tolist()},
        "constraints": {"decay_per_s": settings.decay, "max_spectral_radius": math.exp(-settings.decay * ts),
                        "disk_margin": settings.disk_margin, "multiloop_disk_margin": settings.multiloop_disk_margin,
                        "noise_share": settings.noise_share,
                        "box": settings.box, "box_keys": list(CHAIN_BOX_KEYS),
                        "tau_max": [s.problem.tau_max for s in search.joints]},
        "start": chain_check(chain, frequencies).as_dict(),
        "nominal": chain_check(choice.scenario, frequencies).as_dict(),
        "grid": [{"factors": f, **c.as_dict()} for f, c in choice.corners],
        "corners": {"count": len(checks), "all_stable": all(c.radius < 1 for c in checks),
                    "max_spectral_radius": max(c.radius for c in checks),
                    "min_disk_margin_tau_m": float(min(np.min(c.disk_margins) for c in checks)),
                    "min_multiloop_disk_margin": min(c.multiloop_disk_margin for c in checks)},
        "set": choice.label,
        "choice": "of the distinct sets of the joints' candidates, rank by rank and along the search paths, the one "
                  "that passes the robot's checks with the least worst RMS e under the scenario's reference",
        "nonlinear": {**choice.moving, "worst_rms_e": max(choice.moving["worst_rms_e"]),
                      "worst_rms_e_per_joint": choice.moving["worst_rms_e"]},
        "nonlinear_held": {**choice.held, "worst_rms_e": max(choice.held["worst_rms_e"]),
                           "worst_rms_e_per_joint": choice.held["worst_rms_e"], "factor": tuning.NONLINEAR_FACTOR},
        "montecarlo": _box_study(choice.scenario, settings.box, mc_runs, settings.seed) if mc_runs else None,
        "search": {"optimiser": "scipy.optimize.differential_evolution, per joint", "seed": settings.seed,
                   "settings": settings.as_dict(), "evaluations": sum(s.evaluations for s in search.joints),
                   "interrupted": search.interrupted},
    }


def chain_bode_comparison(start: ChainScenario, tuned: ChainScenario, path):
    """PNG: |e[j]/tau_ext[j]| per joint and sigma_min(I + L) at the motor torques, sampled at
    Ts, for the starting (dashed) and the tuned (solid) gains."""
    from .plots import finish_frequency_plot, new_figure

    w = tuning.frequency_grid(tuned.ts, 300)
    fig = new_figure(path, figsize=(11, 4))
    left, right = fig.subplots(1, 2)
    for scenario, style, label in ((start, "--", "start"), (tuned, "-", "tuned")):
        parts = linear_parts(scenario)
        closed = linearize_chain(scenario, discrete=True, parts=parts)
        gains = np.array([block(closed, frequency_response(closed, x), "tau_ext", "e") for x in w])
        for j in range(scenario.n_joints):
            left.loglog(w, np.abs(gains[:, j, j]), style, color=f"C{j % 10}", lw=1,
                        label=f"e[{j}]/tau_ext[{j}]" if label == "tuned" else None)
        loop = loop_responses(linearize_chain(scenario, discrete=True, open_at_tau_m=True, parts=parts), w)
        right.loglog(w, np.linalg.svd(np.eye(scenario.n_joints) + loop, compute_uv=False)[:, -1], style, color="k",
                     label=f"sigma_min(I + L), {label}")
    left.set_ylabel("gain [rad/(N m)]")
    left.set_title("closed loop, ISMC off (dashed: start)")
    right.axhline(1.0, color="grey", lw=0.8, ls=":")
    right.set_title("every loop broken at tau_m: return difference")
    title = f"{tuned.name}: starting against tuned gains, {tuned.n_joints} joints (sampled at Ts = {tuned.ts:g} s)"
    return finish_frequency_plot(fig, (left, right), title, path, dpi=100)
