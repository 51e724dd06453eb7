"""The tuner's verification and certificate: ``flexjoint.tune`` (docs/tuning.md).

After the search (:mod:`flexjoint.tuning`), each of the best candidates is checked

1. on the linear sampled-data loop at every point of a 3^5 grid over the box (stability with
   the decay margin, the disk margins, the noise torque), and at the nominal plant with
   python-control's ``disk_margins`` for the certificate;
2. in nonlinear simulation at every corner of the box, with the scenario's actuator limit and
   sensor model, on the batch engine, and at the nominal plant with a step reference: bounded,
   and a worst RMS e within :data:`tuning.NONLINEAR_FACTOR` of the predicted worst amplitude;

the first candidate that passes both (best objective first) is kept, and a Monte Carlo study
over the box (uniform draws of the five plant parameters) gives the statistics the certificate
reports. A robot's scenario (``[[joints]]``) is tuned joint by joint and certified whole
(:mod:`flexjoint.chain_tuning`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import control
import numpy as np

from . import chain_tuning, tuning
from .analysis import broken_loop
from .batch import simulate_batch
from . import strictjson
from .montecarlo import montecarlo
from .chain import ChainScenario
from .scenario import Scenario, ScenarioError
from .tuning import NONLINEAR_FACTOR, TuningFailed


@dataclass
class Tuned:
    """What :func:`tune` returns: the tuned scenario, its certificate and the search."""

    scenario: Scenario | ChainScenario
    start: Scenario | ChainScenario
    certificate: dict
    search: tuning.Search | chain_tuning.ChainSearch

    def __repr__(self) -> str:
        c = self.certificate
        return (f"Tuned({self.scenario.name}: worst-corner amplitude {c['objective']['worst_amplitude']:.3g} rad, "
                f"nonlinear worst RMS e {c['nonlinear']['worst_rms_e']:.3g} rad, interrupted={c['search']['interrupted']})")

    def summary(self) -> list[str]:
        """What ``flexjoint tune`` prints: the gains and the worst corner's numbers."""
        c = self.certificate
        margins = (f"min disk margins {c['corners']['min_disk_margin_tau_m']:.3g} (tau_m), "
                   f"{c['corners']['min_disk_margin_th_d']:.3g} (th_d)" if "min_disk_margin_th_d" in c["corners"] else
                   f"min disk margin {c['corners']['min_disk_margin_tau_m']:.3g} (each tau_m[j], the others closed), "
                   f"multiloop {c['corners']['min_multiloop_disk_margin']:.3g}")
        peak = np.atleast_1d(c["nonlinear"]["worst_peak_tau_m"])
        limits = np.atleast_1d(c["constraints"]["tau_max"])
        limit = " (no actuator.tau_max: nothing limits it)" if all(t is None for t in limits) else ""
        nonlinear = (f"nonlinear RMS e {c['nonlinear_held']['worst_rms_e']:.3g} rad with the references held, "
                     f"{c['nonlinear']['worst_rms_e']:.3g} rad with the scenario's ({c['set']})"
                     if "nonlinear_held" in c else f"nonlinear RMS e {c['nonlinear']['worst_rms_e']:.3g} rad")
        return ["gains: " + ", ".join(f"{k} = {v:.6g}" for k, v in c["gains"].items()),
                f"worst corner: predicted amplitude {c['objective']['worst_amplitude']:.3g} rad, {nonlinear}; {margins}",
                "peak |tau_m| at the corners: " + ", ".join(f"{p:.4g}" for p in peak) + " N m" + limit]


def _corner_batch(scenario: Scenario, box: float):
    """The nonlinear runs at the 2^5 corners: the physical plant scaled, the model nominal."""
    rows = tuning.corners(box)
    overrides = {f"plant.{k}": [scenario.get(f"plant.{k}") * r[k] for r in rows] for k in tuning.BOX_KEYS}
    return rows, simulate_batch(scenario, overrides, progress=False)


def _step_run(scenario: Scenario) -> dict:
    """The nominal plant with the reference replaced by a step to its final value: under an actuator
    limit, the hardest request for the conditioning (T-eq. 50), which a smooth reference avoids."""
    from .analysis import reference_value
    from .api import simulate

    result = simulate(scenario.with_values({"reference.q_d": reference_value(scenario)}), log=False)
    return {"diverged": result.diverged, "rms_e": result.metrics()["rms_e"]}


def _nonlinear(scenario: Scenario, box: float) -> dict:
    rows, batch = _corner_batch(scenario, box)
    bounded = bool(np.all(batch.completed & ~batch["diverged"]))
    rms = batch["rms_e"]
    step = _step_run(scenario)
    worst = max(float(np.nanmax(rms)), step["rms_e"]) if bounded and not step["diverged"] else math.inf
    return {"bounded": bounded and not step["diverged"], "worst_rms_e": worst,
            "worst_peak_tau_m": float(np.nanmax(batch["peak_tau_m"])),
            "corners": [{"factors": r, "rms_e": float(e)} for r, e in zip(rows, rms)], "step": step}


def _grid_passes(problem: tuning.Problem, values: dict) -> tuple[bool, list]:
    _, feasible, _, checks = problem.judge(values, tuning.interior_grid(problem.settings.box))
    return feasible, checks


def _nominal_margins(scenario: Scenario, frequencies: np.ndarray) -> dict:
    """python-control's disk margins at the nominal plant, both break points."""
    out = {}
    for at in ("tau_m", "th_d"):
        dm, dgm, dpm = control.disk_margins(broken_loop(scenario, at, discrete=True), frequencies)
        out[at] = {"disk_margin": float(dm), "gain_margin_db": float(dgm), "phase_margin_deg": float(dpm)}
    return out


def _box_study(scenario: Scenario, box: float, n: int, seed: int) -> dict:
    vary = [{"key": f"plant.{k}", "dist": "uniform", "fraction": box} for k in tuning.BOX_KEYS]
    study = montecarlo(scenario.with_values({"montecarlo.vary": vary}), n, seed, progress=False)
    return study.summary()


def tune(scenario: Scenario | ChainScenario, settings: tuning.Settings | None = None, mc_runs: int = 1000,
         progress=None) -> Tuned:
    """Tunes the free gains of ``scenario`` and certifies the result (docs/tuning.md).

    Parameters
    ----------
    scenario : Scenario or ChainScenario
        The starting point: plant, disturbances, sample period, actuator limit and sensor of the
        verification; its gains start the search. A robot is searched joint by joint and
        certified whole (:mod:`flexjoint.chain_tuning`).
    settings : tuning.Settings
        Free keys, box, margins, seed and search size.
    mc_runs : int
        Monte Carlo runs over the box for the certificate (0 skips it).
    progress : callable, optional
        ``progress(text)`` for one line per generation and stage.

    Returns
    -------
    Tuned
        Ctrl-C during the search keeps the best candidate so far (``certificate["search"]
        ["interrupted"]``); the verification still runs.
    """
    settings = settings or tuning.Settings()
    say = progress or (lambda text: None)
    if isinstance(scenario, ChainScenario):
        return _tune_chain(scenario, settings, mc_runs, say)
    if settings.multiloop_disk_margin:
        raise ScenarioError(f"tune: multiloop_disk_margin = {settings.multiloop_disk_margin!r} applies to robots "
                            "([[joints]]); a one-link loop's disk margin is disk_margin")

    def per_generation(g, n, best):
        if best is not None:
            say(f"generation {g}/{n}: best worst-corner amplitude {best.worst_amplitude:.4g} rad"
                + ("" if best.feasible else " (no candidate meets the constraints yet)"))

    search = tuning.search(scenario, settings, per_generation)
    problem = search.problem
    chosen = None
    for rank, candidate in enumerate([c for c in search.candidates if c.feasible][:settings.candidates]):
        tuned = scenario.with_values(candidate.values)
        grid_ok, grid = _grid_passes(problem, candidate.values)
        nonlinear = _nonlinear(tuned, settings.box)
        say(f"candidate {rank + 1}: linear grid {'passes' if grid_ok else 'fails'}, nonlinear corners "
            f"{'bounded' if nonlinear['bounded'] else 'NOT bounded'}, worst RMS e {nonlinear['worst_rms_e']:.3g} rad "
            f"(predicted amplitude {candidate.worst_amplitude:.3g} rad)")
        # The linear judgement has the ISMC off and no limit; a corner whose nonlinear run is
        # far worse than predicted (stuck at the limit, say) rejects the candidate.
        settles = nonlinear["worst_rms_e"] <= NONLINEAR_FACTOR * candidate.worst_amplitude
        if grid_ok and nonlinear["bounded"] and settles:
            chosen = (candidate, tuned, grid, nonlinear)
            break
    if chosen is None:
        raise TuningFailed("no candidate met the constraints on the grid and stayed bounded at every corner; "
                           "widen the free gains or relax --disk-margin/--decay")
    candidate, tuned, grid, nonlinear = chosen
    tuned = _named(tuned, scenario, settings)
    say(f"Monte Carlo over the box: {mc_runs} runs" if mc_runs else "Monte Carlo skipped")
    certificate = {
        "scenario": scenario.name,
        "free": problem.free,
        "gains": candidate.values,
        "start_gains": {k: scenario.get(k) for k in problem.free},
        "objective": {"definition": "worst corner of sum |amplitude| |e/d(exp(j w Ts))|, ISMC off (T-eq. 52)",
                      "worst_amplitude": candidate.worst_amplitude},
        "constraints": {"decay_per_s": settings.decay, "max_spectral_radius": math.exp(-settings.decay * problem.ts),
                        "disk_margin": settings.disk_margin, "noise_share": settings.noise_share,
                        "design_sensor": dict(zip(("count_q", "std_dq", "count_th", "std_dth"), problem.noise)), "tau_max": problem.tau_max},
        "nominal": {"disk_margins": _nominal_margins(tuned, problem.frequencies)},
        "grid": [{"factors": f, "spectral_radius": c.radius, "amplitude": c.amplitude,
                  "disk_margin_tau_m": c.disk_margins["tau_m"], "disk_margin_th_d": c.disk_margins["th_d"],
                  "sensor_tau_m": c.noise_tau_m} for f, c in grid],
        "nonlinear": nonlinear,
        "montecarlo": _box_study(tuned, settings.box, mc_runs, settings.seed) if mc_runs else None,
        "search": {"optimiser": "scipy.optimize.differential_evolution", "seed": settings.seed,
                   "settings": settings.as_dict(), "evaluations": search.evaluations,
                   "generations": search.generations, "interrupted": search.interrupted,
                   "bounds_log10": problem.bounds()},
    }
    corners = [g for g in certificate["grid"] if set(g["factors"].values()) <= {1 - settings.box, 1 + settings.box}]
    certificate["corners"] = {"count": len(corners), "all_stable": all(g["spectral_radius"] < 1 for g in corners),
                              "max_spectral_radius": max(g["spectral_radius"] for g in corners),
                              "min_disk_margin_tau_m": min(g["disk_margin_tau_m"] for g in corners),
                              "min_disk_margin_th_d": min(g["disk_margin_th_d"] for g in corners)}
    return Tuned(tuned, scenario, certificate, search)


def _named(tuned, start, settings: tuning.Settings):
    """The tuned scenario under its own name, its description saying where it came from."""
    return tuned.with_values({"name": f"{start.name}_tuned",
                              "description": f"{start.description} (tuned by flexjoint tune, seed {settings.seed})"})


def _tune_chain(chain: ChainScenario, settings: tuning.Settings, mc_runs: int, say) -> Tuned:
    """A robot's tuning: every joint searched alone, the robot certified whole (chain_tuning)."""
    search = chain_tuning.search_joints(chain, settings, say)
    choice = chain_tuning.choose(chain, search, say)
    if choice is None:
        raise TuningFailed("no set of the joints' candidates met the constraints at every corner of the robot's box "
                           "and stayed bounded there; widen the free gains or relax --disk-margin/--decay")
    say(f"Monte Carlo over the box: {mc_runs} runs" if mc_runs else "Monte Carlo skipped")
    certificate = chain_tuning.certificate_of(chain, search, choice, mc_runs)
    return Tuned(_named(choice.scenario, chain, settings), chain, certificate, search)


def write(result: Tuned, out: Path) -> list[Path]:
    """Writes the tuned scenario (TOML), certificate.json and bode.png into ``out``."""
    import tomli_w

    out.mkdir(parents=True, exist_ok=True)
    toml_path = out / f"{result.scenario.name}.toml"
    toml_path.write_text(f"# Written by flexjoint tune (seed {result.certificate['search']['seed']}); "
                         "certificate.json beside it.\n" + tomli_w.dumps(result.scenario.to_toml_dict()))
    cert_path = out / "certificate.json"
    strictjson.write(cert_path, result.certificate)
    compare = chain_tuning.chain_bode_comparison if isinstance(result.scenario, ChainScenario) else bode_comparison
    bode = compare(result.start, result.scenario, out / "bode.png")
    return [toml_path, cert_path, bode]


def bode_comparison(start: Scenario, tuned: Scenario, path: Path) -> Path:
    """PNG: |e/tau_ext| and |e/tau_f| of the sampled-data loop (ISMC off), and |L| at the motor
    reference and at the motor input, for the starting and the tuned gains."""
    from .analysis import linearize
    from .plots import finish_frequency_plot, new_figure

    ts = tuned.get("sim.Ts")
    w = tuning.frequency_grid(ts, 400)
    fig = new_figure(path, figsize=(12, 4))
    axes = fig.subplots(1, 3)
    for scenario, style, label in ((start, "--", "start"), (tuned, "-", "tuned")):
        closed = linearize(scenario, discrete=True)
        for name, color in (("tau_ext", "C0"), ("tau_f", "C1")):
            mag = np.abs(closed[0, closed.input_labels.index(name)].frequency_response(w).complex.ravel())
            axes[0].loglog(w, mag, style, color=color, label=f"e/{name}, {label}")
        for ax, at in ((axes[1], "th_d"), (axes[2], "tau_m")):
            loop = broken_loop(scenario, at, discrete=True)
            ax.loglog(w, np.abs(loop.frequency_response(w).complex.ravel()), style, label=label)
    for omega in tuning.sines(tuned):
        axes[0].axvline(omega[2], color="grey", lw=0.8, ls=":")
    axes[0].set_title("closed loop, ISMC off [rad/(N m)]")
    axes[1].set_title("|L| broken at th_d")
    axes[2].set_title("|L| broken at tau_m")
    for ax in axes[1:]:
        ax.axhline(1.0, color="grey", lw=0.5)
    return finish_frequency_plot(fig, axes, f"{tuned.name}: starting against tuned gains (sampled at Ts = {ts:g} s)",
                                 path, dpi=100)
