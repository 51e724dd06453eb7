"""Reproduction of the paper's Section IV: run every paper scenario with the printed motor law
(eq. 27) and with the matched law (T-eq. 15), draw Figs. 3-8, compute the metrics and the
verdicts on claims C1-C5, run the Monte Carlo robustness study of scenarios/robustness, and
write metrics.json and REPORT.md."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from . import claims, montecarlo, plots
from .api import simulate
from .files import staged
from .result import METRIC_DOCS, SimulationDiverged
from .scenario import load_scenario
from .shipped import shipped_scenarios

SCENARIOS = shipped_scenarios("paper")
ROBUSTNESS = shipped_scenarios("robustness")
#: The robustness study: controller label -> scenario, N runs, seed.
STUDY = {"proposed": "proposed_mismatch", "IDA-PBC": "idapbc_mismatch", "ISMC without DOB": "ismc_nodob_mismatch"}
MC_RUNS, MC_SEED = 1000, 0
LAWS = {"paper": "printed law (eq. 27)", "matched": "matched law (T-eq. 15)"}
README_BEGIN, README_END = "<!-- reproduce:begin -->", "<!-- reproduce:end -->"
ROBUST_BEGIN, ROBUST_END = "<!-- robustness:begin -->", "<!-- robustness:end -->"


def run_all(scenario_dir: Path = SCENARIOS, law: str = "paper", progress=None) -> dict:
    """Runs every scenario :data:`claims.RUNS` needs with motor law ``law``; returns name -> result."""
    runs = {}
    for i, name in enumerate(claims.RUNS):
        scenario = load_scenario(scenario_dir / f"{name}.toml")
        if law != "paper":
            scenario = scenario.with_values({"controller.idapbc.law": law})
        runs[name] = simulate(scenario)
        if progress:
            progress(f"[{i + 1}/{len(claims.RUNS)}] {name} ({LAWS[law]}): {runs[name].message()}")
    return runs


def robustness_study(n: int = MC_RUNS, seed: int = MC_SEED, progress=None) -> dict:
    """The Monte Carlo study of every controller of :data:`STUDY` (same draws for each).

    Raises KeyboardInterrupt if Ctrl-C stopped a study (whose batch keeps the runs it finished):
    a study of fewer runs than asked for must not pass for the whole one.
    """
    study = {}
    for label, name in STUDY.items():
        study[label] = montecarlo.montecarlo(load_scenario(ROBUSTNESS / f"{name}.toml"), n, seed, progress=progress)
        if study[label].batch.interrupted:
            raise KeyboardInterrupt
    return study


def robustness_block(study: dict) -> str:
    """The README section between the robustness markers."""
    first = next(iter(study.values()))
    return "\n".join([
        ROBUST_BEGIN,
        f"N = {first.n} runs per controller, seed {first.seed}: the physical M, mgl, K, D, B each drawn uniformly "
        "within +-20 % of the paper's values (the controllers keep the nominal model), both disturbances, "
        f"Ts = {first.scenario.get('sim.Ts'):g} s, T = {first.scenario.get('sim.T'):g} s. Regenerate with "
        "`make reproduce`, or one controller with "
        f"`flexjoint montecarlo scenarios/robustness/{first.scenario.name}.toml --n {first.n} --seed {first.seed}`.",
        "",
        montecarlo.summary_markdown(study),
        ROBUST_END,
    ])


def verdict_table(verdicts: dict[str, list[claims.Verdict]]) -> str:
    """Markdown table: one row per claim, one verdict column per law."""
    lines = ["| claim | " + " | ".join(LAWS[law] for law in verdicts) + " |",
             "|---|" + "---|" * len(verdicts)]
    by_law = {law: {v.claim: v for v in vs} for law, vs in verdicts.items()}
    for cid, text in claims.CLAIMS.items():
        cells = [f"**{by_law[law][cid].verdict}**" for law in verdicts]
        lines.append(f"| {cid}: {text} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _metrics_table(runs) -> str:
    keys = ["rms_e", "max_e", "iae", "peak_tau_m", "tv_tau_m", "rms_track", "max_sigma", "tv_th_d"]
    lines = ["| run | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
    for name, r in runs.items():
        m = r.metrics()
        lines.append(f"| {name} | " + " | ".join(f"{m[k]:.4g}" for k in keys) + " |")
    return "\n".join(lines)


def _setup(scenario) -> str:
    g = scenario.get
    return (f"Ts = {g('sim.Ts'):g} s, substeps = {g('sim.substeps')}, T = {g('sim.T'):g} s, metrics window "
            f"[{g('sim.metrics_from'):g}, {g('sim.T'):g}] s; link PD k_p = {g('controller.link.kp'):g}, "
            f"k_d = {g('controller.link.kd'):g} s; DOB order m = {g('controller.dob.order')}, "
            f"w = {g('controller.dob.cutoff'):g} rad/s, fed the {g('controller.dob.input')}; "
            f"B0 = {g('controller.B0'):g} kg m^2; eq. 27 gains K_p' = {g('controller.idapbc.Kp_prime'):g}, "
            f"K_d = {g('controller.idapbc.Kd'):g}, K_f = {g('controller.idapbc.Kf'):g}; matched-law gains "
            f"K_p = {g('controller.idapbc.Kp'):g}, r4 = {g('controller.idapbc.r4'):g}, "
            f"r5 = {g('controller.idapbc.r5'):g}; ISMC d_max = {g('controller.ismc.d_max'):g} N m, "
            f"{g('controller.ismc.switching')} switching.")


def report(all_runs: dict, verdicts: dict, figures: list[Path], study: dict | None = None) -> str:
    """The text of REPORT.md."""
    first = all_runs["paper"]["proposed_both"].scenario
    parts = [
        "# flexjoint: the paper's Section IV, reproduced",
        "",
        "Generated by `flexjoint reproduce` (`make reproduce`); every number below comes from that command.",
        "",
        "## Setup",
        "",
        _setup(first),
        "",
        "## Verdicts",
        "",
        verdict_table(verdicts),
        "",
        "The rules behind each verdict are in `docs/theory.md` (section \"Metrics and claim verdicts\").",
        "",
    ]
    for law, vs in verdicts.items():
        parts += [f"### Reasons, {LAWS[law]}", ""]
        parts += [f"- **{v.claim}** ({v.verdict}): {v.reason}." for v in vs]
        parts.append("")
    parts += ["## Metrics", "", "Definitions: " + "; ".join(f"`{k}` {d}" for k, d in METRIC_DOCS.items()) + ".", ""]
    for law, runs in all_runs.items():
        parts += [f"### {LAWS[law]}", "", _metrics_table(runs), ""]
    if study:
        block = robustness_block(study).split("\n")[1:-1]
        parts += ["## Robustness: Monte Carlo under model mismatch", ""] + block + ["", "![robustness](robustness.png)", ""]
    parts += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures] + [""]
    return "\n".join(parts)


def readme_block(verdicts: dict, figure_dir: str) -> str:
    """The README section between the reproduce markers."""
    figs = " ".join(f"![{n}]({figure_dir}/{n}.png)" for n in plots.FIGURES)
    return "\n".join([README_BEGIN, verdict_table(verdicts), "", figs, README_END])


def update_readme(readme: Path, block: str, begin: str = README_BEGIN, end: str = README_END) -> None:
    """Replaces the text between ``begin`` and ``end`` (both included) with ``block``."""
    text = readme.read_text()
    if begin not in text or end not in text:
        raise ValueError(f"{readme}: markers {begin} ... {end} not found")
    head, rest = text.split(begin, 1)
    tail = rest.split(end, 1)[1]
    readme.write_text(head + block + tail)


def missing_readme_markers(readme: Path, robustness: bool) -> list[str]:
    """The markers :func:`reproduce` will need in ``readme`` and does not find there (the
    robustness pair only with the Monte Carlo study), to check before the runs."""
    text = readme.read_text(encoding="utf-8")
    needed = (README_BEGIN, README_END) + ((ROBUST_BEGIN, ROBUST_END) if robustness else ())
    return [m for m in needed if m not in text]


def reproduce(out: Path, readme: Path | None = None, progress=print, mc_runs: int = MC_RUNS) -> dict:
    """Runs everything, then writes figures, metrics.json and REPORT.md into ``out``.

    With ``readme``, also refreshes its verdict and robustness tables and copies the figures to
    docs/figures. ``mc_runs = 0`` skips the Monte Carlo study. Returns the verdicts by law.
    Nothing is written until every run is done, and the files of ``out`` appear together
    (:func:`flexjoint.files.staged`): Ctrl-C leaves the previous results as they were.
    """
    all_runs = {law: run_all(law=law, progress=progress) for law in LAWS}
    diverged = [f"{law}/{n}: {r.message()}" for law, runs in all_runs.items() for n, r in runs.items() if r.diverged]
    if diverged:
        raise SimulationDiverged(f"diverged runs: {'; '.join(diverged)}")
    verdicts = {law: claims.evaluate(runs) for law, runs in all_runs.items()}
    study = None
    if mc_runs:
        progress(f"Monte Carlo: {mc_runs} runs for each of {', '.join(STUDY)}")
        study = robustness_study(mc_runs)
    with staged(out) as stage:
        figures = [out / p.name for p in plots.paper_figures(all_runs["paper"], stage)]
        metrics = {
            "runs": {law: {n: r.metrics() for n, r in runs.items()} for law, runs in all_runs.items()},
            "claims": {law: [v.__dict__ for v in vs] for law, vs in verdicts.items()},
        }
        if study:
            montecarlo.histogram(study, stage / "robustness.png")
            metrics["robustness"] = {label: r.summary() for label, r in study.items()}
        (stage / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float) + "\n")
        (stage / "REPORT.md").write_text(report(all_runs, verdicts, figures, study))
    if readme is not None:
        _refresh_readme(readme, out, figures, verdicts, study)
    progress(f"wrote {', '.join(p.name for p in figures)}, metrics.json, REPORT.md to {out}")
    return verdicts


def _refresh_readme(readme: Path, out: Path, figures: list[Path], verdicts: dict, study: dict | None) -> None:
    """The README's tables from this reproduction, and its figures in docs/figures beside it."""
    figure_dir = readme.parent / "docs" / "figures"
    figure_dir.mkdir(parents=True, exist_ok=True)
    for path in figures:
        shutil.copy(path, figure_dir / path.name)
    update_readme(readme, readme_block(verdicts, "docs/figures"))
    if study:
        shutil.copy(out / "robustness.png", figure_dir / "robustness.png")
        update_readme(readme, robustness_block(study), ROBUST_BEGIN, ROBUST_END)
