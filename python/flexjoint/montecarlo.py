"""Monte Carlo robustness studies on the batch engine.

The scenario's ``[montecarlo]`` table declares which parameters vary and how (T-eq. 47):
``uniform``: nominal x (1 + fraction U(-1, 1)); ``normal``: nominal x (1 + fraction N(0, 1)),
N truncated at 4 standard deviations so that a physical parameter keeps its sign. Run i draws
its values from its own generator, seeded by (seed, i), so any run can be rebuilt alone; the
worst runs are written out as complete scenario files that ``flexjoint simulate`` replays
exactly. Memory grows with N by one row of metrics per run.

A robot with n joints (a scenario with ``[[joints]]``) varies any number its file sets, shared
or a joint's (``joints[1].K``, ``joints[3].mass``, ``controller.dob.cutoff``); each joint's
controller keeps its nominal model. A run's RMS error and peak torque are those of its worst
joint, and it meets the bound when every joint does.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .batch import BatchResult, scenario_for, simulate_batch
from .chain import JOINT_KEY, ChainScenario
from .chain_batch import chain_scenario_for
from .scenario import SCHEMA, Scenario, ScenarioError, number_value, vary_tables

#: Truncation of the normal distribution, in standard deviations.
NORMAL_CLIP = 4.0
PERCENTILES = (5, 50, 95, 99)


def nominal_value(scenario: Scenario | ChainScenario, key: str, where: str = "") -> float:
    """The scenario's value of a parameter path (a scenario key or a signal term's number);
    validation has checked every ``montecarlo.vary`` key of a one-link scenario. A chain's key
    must be a real number its file sets (a joint's key: in its table or the shared ones)."""
    if not isinstance(scenario, ChainScenario):
        return number_value(scenario.data, key)
    value = scenario.get(key)
    joint_key = JOINT_KEY.match(key)
    if value is None and joint_key:  # a joint's key the joint leaves to the shared tables
        value = scenario.get(joint_key.group(2))
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where}: not a number this scenario's file sets (got {value!r}); "
                            "a robot's Monte Carlo varies the numbers its file gives")
    return float(value)


def setting(scenario: Scenario | ChainScenario, name: str):
    """``montecarlo.<name>``: the scenario's value, or the schema's default."""
    value = scenario.get(f"montecarlo.{name}")
    return SCHEMA["montecarlo"][name].default if value is None else value


def vary_entries(scenario: Scenario | ChainScenario) -> list[dict]:
    """The ``montecarlo.vary`` tables, checked."""
    if isinstance(scenario, ChainScenario):
        return vary_tables("montecarlo.vary", scenario.raw.get("montecarlo", {}).get("vary", []))
    return scenario.data["montecarlo"]["vary"]


def draw(scenario: Scenario | ChainScenario, n: int, seed: int) -> dict[str, np.ndarray]:
    """Per-run values of every varied parameter: run i uses ``default_rng([seed, i])``."""
    vary = vary_entries(scenario)
    if not vary:
        raise ScenarioError("montecarlo.vary: empty; declare at least one parameter to vary")
    nominal = np.array([nominal_value(scenario, v["key"], f"montecarlo.vary[{i}].key = {v['key']!r}")
                        for i, v in enumerate(vary)])
    fraction = np.array([v["fraction"] for v in vary])
    normal = np.array([v["dist"] == "normal" for v in vary])
    values = np.empty((n, len(vary)))
    for i in range(n):
        rng = np.random.default_rng([seed, i])
        u = rng.uniform(-1.0, 1.0, len(vary))
        z = np.clip(rng.standard_normal(len(vary)), -NORMAL_CLIP, NORMAL_CLIP)
        values[i] = nominal * (1.0 + fraction * np.where(normal, z, u))
    return {v["key"]: values[:, j] for j, v in enumerate(vary)}


@dataclass
class MonteCarloResult:
    """A Monte Carlo study: its inputs, the batch rows and the summary."""

    scenario: Scenario
    seed: int
    draws: dict
    batch: BatchResult

    @property
    def n(self) -> int:
        return len(self.batch)

    def per_run(self, metric: str) -> np.ndarray:
        """A metric of every run; for a robot with n joints, its worst joint's (the largest)."""
        if not self.batch.n_joints:
            return self.batch[metric]
        joints = np.column_stack([self.batch[f"{metric}[{j}]"] for j in range(self.batch.n_joints)])
        return np.max(joints, axis=1)

    def summary(self) -> dict:
        """Share of runs that stay bounded and meet the error bound, percentiles of RMS e and
        peak |tau_m| over the bounded runs (a robot's: of each run's worst joint)."""
        done = self.batch.completed
        bounded = done & ~self.batch["diverged"]
        bound = setting(self.scenario, "error_bound")
        rms, peak = self.per_run("rms_e")[bounded], self.per_run("peak_tau_m")[bounded]
        pct = lambda x: {f"p{p}": float(np.percentile(x, p)) if len(x) else float("nan") for p in PERCENTILES}
        return {
            "runs": int(done.sum()), "bounded": float(bounded.sum() / max(done.sum(), 1)),
            "meets_bound": float(np.sum(rms <= bound) / max(done.sum(), 1)), "error_bound": bound,
            "rms_e": pct(rms), "peak_tau_m": pct(peak), "interrupted": self.batch.interrupted,
        }

    def worst(self, count: int | None = None) -> list[int]:
        """Run indices, worst first: diverged runs, then the largest RMS error."""
        count = setting(self.scenario, "worst") if count is None else count
        done = np.flatnonzero(self.batch.completed)
        key = np.where(self.batch["diverged"][done], np.inf, self.per_run("rms_e")[done])
        return [int(i) for i in done[np.argsort(-key, kind="stable")][:count]]

    def run_scenario(self, index: int) -> Scenario | ChainScenario:
        """The complete scenario of run ``index`` (the drawn values in place)."""
        if isinstance(self.scenario, ChainScenario):
            return chain_scenario_for(self.scenario, self.draws, index)
        return scenario_for(self.scenario, self.draws, index)


def montecarlo(scenario: Scenario | ChainScenario, n: int, seed: int, progress=None, client=None) -> MonteCarloResult:
    """Runs ``n`` draws of the scenario's ``[montecarlo]`` declaration on the batch engine."""
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ScenarioError(f"--n = {n!r}: allowed values are integers >= 1")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ScenarioError(f"--seed = {seed!r}: allowed values are integers >= 0")
    draws = draw(scenario, n, seed)
    batch = simulate_batch(scenario, draws, progress=progress, client=client)
    return MonteCarloResult(scenario, seed, draws, batch)


def summary_markdown(results: dict[str, MonteCarloResult]) -> str:
    """One row per study: bounded share, share within the bound, RMS e and peak torque percentiles."""
    lines = ["| controller | runs | bounded | RMS e <= bound | RMS e p50 [rad] | RMS e p95 [rad] | RMS e p99 [rad] "
             "| peak tau_m p50 [N m] | peak tau_m p99 [N m] |", "|---|---|---|---|---|---|---|---|---|"]
    for name, r in results.items():
        s = r.summary()
        lines.append(f"| {name} | {s['runs']} | {s['bounded']:.1%} | {s['meets_bound']:.1%} (bound {s['error_bound']:g} rad) "
                     f"| {s['rms_e']['p50']:.4g} | {s['rms_e']['p95']:.4g} | {s['rms_e']['p99']:.4g} "
                     f"| {s['peak_tau_m']['p50']:.4g} | {s['peak_tau_m']['p99']:.4g} |")
    return "\n".join(lines)


def first_of(results: dict[str, MonteCarloResult]) -> MonteCarloResult:
    return next(iter(results.values()))


def histogram(results: dict[str, MonteCarloResult], path: Path) -> Path:
    """Histograms of RMS e and peak |tau_m| of the bounded runs, one colour per study."""
    from .plots import new_figure

    fig = new_figure(path, figsize=(10, 3.5))
    left, right = fig.subplots(1, 2)
    for name, r in results.items():
        ok = r.batch.completed & ~r.batch["diverged"]
        left.hist(r.per_run("rms_e")[ok], bins=40, alpha=0.6, label=name)
        right.hist(r.per_run("peak_tau_m")[ok], bins=40, alpha=0.6, label=name)
    joints = " (worst joint)" if first_of(results).batch.n_joints else ""
    left.set_xlabel(f"RMS e over the window{joints} [rad]")
    right.set_xlabel(f"peak |tau_m|{joints} [N m]")
    for ax in (left, right):
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    first = first_of(results)
    fig.suptitle(f"Monte Carlo, N = {first.n}, seed {first.seed}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def write_worst(result: MonteCarloResult, out: Path) -> list[Path]:
    """Writes the worst runs as scenario files (``flexjoint simulate`` replays each exactly)."""
    import tomli_w

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for index in result.worst():
        raw = result.run_scenario(index).to_toml_dict()
        raw.pop("montecarlo", None)
        raw["name"] = f"{result.scenario.name}_seed{result.seed}_run{index}"
        raw["description"] = f"run {index} of a Monte Carlo study of {result.scenario.name}, seed {result.seed}"
        path = out / f"{raw['name']}.toml"
        path.write_text(tomli_w.dumps(raw))
        paths.append(path)
    return paths
