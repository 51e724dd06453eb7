"""Monte Carlo robustness studies on the batch engine.

The scenario's ``[montecarlo]`` table declares which parameters vary and how (T-eq. 47):
``uniform``: nominal x (1 + fraction U(-1, 1)); ``normal``: nominal x (1 + fraction N(0, 1)),
N truncated at 4 standard deviations so that a physical parameter keeps its sign. Run i draws
its values from its own generator, seeded by (seed, i), so any run can be rebuilt alone; the
worst runs are written out as complete scenario files that ``flexjoint simulate`` replays
exactly. Memory grows with N by one row of metrics per run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .batch import BatchResult, scenario_for, simulate_batch
from .chain import one_link
from .scenario import Scenario, ScenarioError, number_value

#: Truncation of the normal distribution, in standard deviations.
NORMAL_CLIP = 4.0
PERCENTILES = (5, 50, 95, 99)


def nominal_value(scenario: Scenario, key: str) -> float:
    """The scenario's value of a parameter path (a scenario key or a signal term's number);
    validation has checked every ``montecarlo.vary`` key."""
    return number_value(scenario.data, key)


def draw(scenario: Scenario, n: int, seed: int) -> dict[str, np.ndarray]:
    """Per-run values of every varied parameter: run i uses ``default_rng([seed, i])``."""
    vary = scenario.data["montecarlo"]["vary"]
    if not vary:
        raise ScenarioError("montecarlo.vary: empty; declare at least one parameter to vary")
    nominal = np.array([nominal_value(scenario, v["key"]) for v in vary])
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

    def summary(self) -> dict:
        """Share of runs that stay bounded and meet the error bound, percentiles of RMS e and
        peak |tau_m| over the bounded runs."""
        done = self.batch.completed
        bounded = done & ~self.batch["diverged"]
        bound = self.scenario.get("montecarlo.error_bound")
        rms, peak = self.batch["rms_e"][bounded], self.batch["peak_tau_m"][bounded]
        pct = lambda x: {f"p{p}": float(np.percentile(x, p)) if len(x) else float("nan") for p in PERCENTILES}
        return {
            "runs": int(done.sum()), "bounded": float(bounded.sum() / max(done.sum(), 1)),
            "meets_bound": float(np.sum(rms <= bound) / max(done.sum(), 1)), "error_bound": bound,
            "rms_e": pct(rms), "peak_tau_m": pct(peak), "interrupted": self.batch.interrupted,
        }

    def worst(self, count: int | None = None) -> list[int]:
        """Run indices, worst first: diverged runs, then the largest RMS error."""
        count = self.scenario.get("montecarlo.worst") if count is None else count
        done = np.flatnonzero(self.batch.completed)
        key = np.where(self.batch["diverged"][done], np.inf, self.batch["rms_e"][done])
        return [int(i) for i in done[np.argsort(-key, kind="stable")][:count]]

    def run_scenario(self, index: int) -> Scenario:
        """The complete scenario of run ``index`` (the drawn values in place)."""
        return scenario_for(self.scenario, self.draws, index)


def montecarlo(scenario: Scenario, n: int, seed: int, progress=None, client=None) -> MonteCarloResult:
    """Runs ``n`` draws of the scenario's ``[montecarlo]`` declaration on the batch engine."""
    one_link(scenario, "flexjoint.montecarlo")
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


def histogram(results: dict[str, MonteCarloResult], path: Path) -> Path:
    """Histograms of RMS e and peak |tau_m| of the bounded runs, one colour per study."""
    from .plots import new_figure

    fig = new_figure(path, figsize=(10, 3.5))
    left, right = fig.subplots(1, 2)
    for name, r in results.items():
        ok = r.batch.completed & ~r.batch["diverged"]
        left.hist(r.batch["rms_e"][ok], bins=40, alpha=0.6, label=name)
        right.hist(r.batch["peak_tau_m"][ok], bins=40, alpha=0.6, label=name)
    left.set_xlabel("RMS e over the window [rad]")
    right.set_xlabel("peak |tau_m| [N m]")
    for ax in (left, right):
        ax.set_ylabel("runs")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    first = next(iter(results.values()))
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
