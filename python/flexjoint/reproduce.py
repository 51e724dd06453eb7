"""Reproduction of the paper's Section IV: run every paper scenario with the printed motor law
(eq. 27) and with the matched law (T-eq. 15), and the same scenarios with the tuned presets of
scenarios/tuned (their own gains and motor law, a smooth reference, an actuator limit); draw
Figs. 3-8 for both, compute the metrics and the verdicts on claims C1-C5, run the Monte Carlo
robustness study of scenarios/robustness, and write metrics.json and REPORT.md."""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from . import claims, joints_report, plots, strictjson
from .montecarlo import histogram, montecarlo, summary_markdown
from .api import simulate
from .files import staged
from .result import METRIC_DOCS, SimulationDiverged
from .scenario import load_scenario
from .shipped import shipped_scenarios

SCENARIOS = shipped_scenarios("paper")
TUNED = shipped_scenarios("tuned")
ROBUSTNESS = shipped_scenarios("robustness")
#: The robustness study: controller label -> scenario, N runs, seed.
STUDY = {"proposed": "proposed_mismatch", "IDA-PBC": "idapbc_mismatch", "ISMC without DOB": "ismc_nodob_mismatch"}
MC_RUNS, MC_SEED = 1000, 0
LAWS = {"paper": "printed law (eq. 27)", "matched": "matched law (T-eq. 15)"}
#: Verdict columns: the paper's scenarios under each law, then the tuned presets (law as in the files).
COLUMNS = {**LAWS, "tuned": "tuned gains (scenarios/tuned)"}
#: |tau_m| >= tau_max - LIMIT_TOL counts as at the actuator limit [N m].
LIMIT_TOL = 1e-9
#: A tuner's certificate beside the tuned presets, summarised in REPORT.md if present.
CERTIFICATE = "certificate.json"
README_BEGIN, README_END = "<!-- reproduce:begin -->", "<!-- reproduce:end -->"
ROBUST_BEGIN, ROBUST_END = "<!-- robustness:begin -->", "<!-- robustness:end -->"


def run_all(scenario_dir: Path = SCENARIOS, law: str | None = None, progress=None) -> dict:
    """Runs every scenario :data:`claims.RUNS` needs from ``scenario_dir``, with motor law ``law``
    (None: the law each file sets); returns name -> result."""
    runs = {}
    for i, name in enumerate(claims.RUNS):
        scenario = load_scenario(scenario_dir / f"{name}.toml")
        if law is not None and scenario.get("controller.idapbc.law") != law:
            scenario = scenario.with_values({"controller.idapbc.law": law})
        runs[name] = simulate(scenario)
        if progress:
            label = LAWS[law] if law else f"{scenario_dir.name}, {scenario.get('controller.idapbc.law')} law"
            progress(f"[{i + 1}/{len(claims.RUNS)}] {name} ({label}): {runs[name].message()}")
    return runs


def limit_stats(result) -> dict:
    """The actuator limit of a run: ``tau_max`` (None without one), the peak |tau_m| [N m], and
    the time spent at the limit, |tau_m| >= tau_max - :data:`LIMIT_TOL`, from the log [s]."""
    tau_max = result.scenario.get("actuator.tau_max")
    tau_m = abs(result["tau_m"])
    dt = result.scenario.get("sim.Ts") * result.scenario.get("sim.decimate")
    at_limit = 0.0 if tau_max is None else float((tau_m >= tau_max - LIMIT_TOL).sum() * dt)
    return {"tau_max": tau_max, "peak_abs_tau_m": float(tau_m.max(initial=0.0)), "time_at_limit": at_limit}


def robustness_study(n: int = MC_RUNS, seed: int = MC_SEED, progress=None) -> dict:
    """The Monte Carlo study of every controller of :data:`STUDY` (same draws for each).

    Raises KeyboardInterrupt if Ctrl-C stopped a study (whose batch keeps the runs it finished):
    a study of fewer runs than asked for must not pass for the whole one.
    """
    study = {}
    for label, name in STUDY.items():
        study[label] = montecarlo(load_scenario(ROBUSTNESS / f"{name}.toml"), n, seed, progress=progress)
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
        summary_markdown(study),
        ROBUST_END,
    ])


def verdict_table(verdicts: dict[str, list[claims.Verdict]], labels: dict[str, str] = COLUMNS) -> str:
    """Markdown table: one row per claim, one verdict column per key of ``verdicts``, headed by
    its label in ``labels``."""
    lines = ["| claim | " + " | ".join(labels[key] for key in verdicts) + " |",
             "|---|" + "---|" * len(verdicts)]
    by_key = {key: {v.claim: v for v in vs} for key, vs in verdicts.items()}
    for cid, text in claims.CLAIMS.items():
        cells = [f"**{by_key[key][cid].verdict}**" for key in verdicts]
        lines.append(f"| {cid}: {text} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _metrics_table(runs) -> str:
    keys = [k for k in METRIC_DOCS if k != "window"]  # every metric of the run; the window is in the text
    lines = ["| run | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
    for name, r in runs.items():
        m = r.metrics()
        lines.append(f"| {name} | " + " | ".join(f"{m[k]:.4g}" for k in keys) + " |")
    return "\n".join(lines)


def _term(term: dict) -> str:
    a, t0 = term["amplitude"], term["t0"]
    if term["kind"] == "step":
        return f"step of {a:g} rad at t = {t0:g} s"
    if term["kind"] == "quintic":
        return f"quintic (minimum-jerk) move of {a:g} rad over [{t0:g}, {t0 + term['duration']:g}] s"
    if term["kind"] == "sine":
        return f"{a:g} sin({term['omega']:g} t + {term['phase']:g}) rad from t = {t0:g} s"
    return f"{term['kind']} {a:g} rad"


def reference_text(scenario) -> str:
    """The reference q_d in words, e.g. "step of 1 rad at t = 0 s"."""
    return " + ".join(_term(t) for t in scenario.get("reference.q_d")) or "0"


def limit_text(scenario) -> str:
    """The actuator limit in words."""
    tau_max = scenario.get("actuator.tau_max")
    if tau_max is None:
        return "no actuator limit"
    return (f"actuator limit tau_max = {tau_max:g} N m (realisable reference back to q_d at "
            f"{scenario.get('actuator.reference_rate'):g} rad/s)")


def _setup(scenario, laws: tuple[str, ...] | None = None) -> str:
    """One line: the reference, the actuator limit, the timing and the gains of ``scenario``; the
    motor-law gains of every law in ``laws`` (None: only the law the scenario sets)."""
    g = scenario.get
    gains = {"paper": f"eq. 27 gains K_p' = {g('controller.idapbc.Kp_prime'):g}, K_d = {g('controller.idapbc.Kd'):g}, "
                      f"K_f = {g('controller.idapbc.Kf'):g}",
             "matched": f"matched-law gains K_p = {g('controller.idapbc.Kp'):g}, r4 = {g('controller.idapbc.r4'):g}, "
                        f"r5 = {g('controller.idapbc.r5'):g}"}
    motor = "; ".join(gains[law] for law in laws) if laws else \
        f"motor law {g('controller.idapbc.law')!r}, {gains[g('controller.idapbc.law')]}"
    return (f"q_d: {reference_text(scenario)}; {limit_text(scenario)}; "
            f"Ts = {g('sim.Ts'):g} s, substeps = {g('sim.substeps')}, T = {g('sim.T'):g} s, metrics window "
            f"[{g('sim.metrics_from'):g}, {g('sim.T'):g}] s; link PD k_p = {g('controller.link.kp'):g}, "
            f"k_d = {g('controller.link.kd'):g} s; DOB order m = {g('controller.dob.order')}, "
            f"w = {g('controller.dob.cutoff'):g} rad/s, fed the {g('controller.dob.input')}; "
            f"B0 = {g('controller.B0'):g} kg m^2; {motor}; ISMC d_max = {g('controller.ismc.d_max'):g} N m, "
            f"{g('controller.ismc.switching')} switching.")


def _summary(value) -> str:
    """A short text for one certificate entry: numbers to 4 digits, tables by their plain fields,
    lists by their length and the range of each numeric field their tables share."""
    if value is None or isinstance(value, (bool, str)):
        return str(value)
    if isinstance(value, (int, float)):
        return f"{value:.4g}"
    if isinstance(value, dict):
        plain = [f"{k} = {_summary(v)}" for k, v in value.items() if not isinstance(v, (dict, list))]
        nested = [k for k, v in value.items() if isinstance(v, (dict, list))]
        return ", ".join(plain + ([f"({', '.join(nested)} not shown)"] if nested else [])) or "(empty)"
    if isinstance(value, list):
        text = f"{len(value)} entr{'y' if len(value) == 1 else 'ies'}"
        tables = [v for v in value if isinstance(v, dict)]
        if tables and len(tables) == len(value):
            fields = []
            for key in tables[0]:
                vals = [t.get(key) for t in tables]
                if all(isinstance(v, bool) for v in vals):
                    fields.append(f"{key} true in {sum(vals)} of {len(vals)}")
                elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
                    fields.append(f"{key} {min(vals):.4g} .. {max(vals):.4g}")
            text += (": " + ", ".join(fields)) if fields else ""
        return text
    return repr(value)


def certificate_summary(cert: dict) -> list[str]:
    """Markdown bullets on a tuner's certificate: its ``objective``, ``nominal`` and ``corners``
    entries, those present; anything else in it is left out."""
    if not isinstance(cert, dict):
        return [f"- not a JSON object ({type(cert).__name__})"]
    lines = [f"- **{key}**: {_summary(cert[key])}" for key in ("objective", "nominal", "corners") if key in cert]
    return lines or ["- no `objective`, `nominal` or `corners` entry"]


def load_certificate(scenario_dir: Path = TUNED) -> dict | None:
    """The certificate beside the tuned presets (:data:`CERTIFICATE`), None if there is none."""
    path = scenario_dir / CERTIFICATE
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        return {"objective": f"could not be read: {e}"}


def _limit_table(runs) -> str:
    lines = ["| run | tau_max [N m] | peak abs(tau_m) [N m] | time at the limit [s] |", "|---|---|---|---|"]
    for name, r in runs.items():
        s = limit_stats(r)
        tau_max = "none" if s["tau_max"] is None else f"{s['tau_max']:g}"
        lines.append(f"| {name} | {tau_max} | {s['peak_abs_tau_m']:.4g} | {s['time_at_limit']:.4g} |")
    return "\n".join(lines)


def tuned_section(runs: dict, verdicts: list[claims.Verdict], certificate: dict | None = None) -> list[str]:
    """The lines of REPORT.md's "Tuned gains" section."""
    parts = [
        "## Tuned gains",
        "",
        f"The scenarios of `scenarios/{TUNED.name}/`: the same ten runs with tuned gains (motor law as in the files), "
        "a smooth reference and an actuator limit. Setup of `proposed_both`:",
        "",
        _setup(runs["proposed_both"].scenario),
        "",
        "### Reasons, tuned gains",
        "",
    ]
    parts += [f"- **{v.claim}** ({v.verdict}): {v.reason}." for v in verdicts]
    parts += ["", "### Metrics, tuned gains", "", _metrics_table(runs), "",
              "### Actuator limit, tuned gains", "",
              f"At the limit: abs(tau_m) >= tau_max - {LIMIT_TOL:g} N m, counted over the logged samples.", "",
              _limit_table(runs), ""]
    if certificate is not None:
        parts += [f"### Certificate (`scenarios/{TUNED.name}/{CERTIFICATE}`)", ""]
        parts += certificate_summary(certificate) + [""]
    return parts


@dataclass
class Tuned:
    """The tuned presets' runs, their verdicts, their figures and the tuner's certificate (if any)."""

    runs: dict
    verdicts: list
    figures: list = field(default_factory=list)
    certificate: dict | None = None


def run_tuned(scenario_dir: Path = TUNED, progress=None) -> Tuned:
    """Runs the tuned presets (motor law as in the files) and evaluates C1-C5 on them."""
    runs = run_all(scenario_dir, progress=progress)
    return Tuned(runs, claims.evaluate(runs), certificate=load_certificate(scenario_dir))


def report(all_runs: dict, verdicts: dict, figures: list[Path], study: dict | None = None,
           tuned: Tuned | None = None, joints: joints_report.JointRuns | None = None) -> str:
    """The text of REPORT.md."""
    first = all_runs["paper"]["proposed_both"].scenario
    columns = {**verdicts, "tuned": tuned.verdicts} if tuned else verdicts
    parts = [
        "# flexjoint: the paper's Section IV, reproduced",
        "",
        "Generated by `flexjoint reproduce` (`make reproduce`); every number below comes from that command.",
        "",
        "## Setup",
        "",
        _setup(first, tuple(LAWS)),
        "",
        "## Verdicts",
        "",
        verdict_table(columns),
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
    if tuned:
        parts += tuned_section(tuned.runs, tuned.verdicts, tuned.certificate)
    if study:
        block = robustness_block(study).split("\n")[1:-1]
        parts += ["## Robustness: Monte Carlo under model mismatch", ""] + block + ["", "![robustness](robustness.png)", ""]
    if joints:
        parts += joints_report.section(joints)
    parts += ["## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures] + [""]
    if tuned and tuned.figures:
        parts += ["### Tuned gains", ""] + [f"![{p.stem}]({p.parent.name}/{p.name})" for p in tuned.figures] + [""]
    return "\n".join(parts)


def tuned_caption(tuned: Tuned, paper_rms_e: float | None = None) -> str:
    """The line above the README's tuned figures, with the tuned proposed controller's error and
    torque under both disturbances (and the paper's gains' error, where given)."""
    run = tuned.runs["proposed_both"]
    s, limit = run.scenario, limit_stats(run)
    paper = f" (paper's gains: {paper_rms_e:.3g} rad)" if paper_rms_e is not None else ""
    return (f"The same figures for the tuned presets of `scenarios/{TUNED.name}/` "
            f"(q_d: {reference_text(s)}; {limit_text(s)}). With both disturbances the tuned proposed "
            f"controller's RMS e over [{s.get('sim.metrics_from'):g}, {s.get('sim.T'):g}] s is "
            f"{run.metrics()['rms_e']:.3g} rad{paper}, its peak |tau_m| {limit['peak_abs_tau_m']:.4g} N m, "
            f"{limit['time_at_limit']:.3g} s at the limit:")


def readme_block(verdicts: dict, figure_dir: str, tuned: Tuned | None = None) -> str:
    """The README section between the reproduce markers: the verdicts of the paper's scenarios by
    law and of the tuned presets (run here unless ``tuned`` is given), and both rows of figures."""
    tuned = tuned or run_tuned()
    figs = " ".join(f"![{n}]({figure_dir}/{n}.png)" for n in plots.FIGURES)
    tuned_figs = " ".join(f"![{n} tuned]({figure_dir}/{TUNED.name}/{n}.png)" for n in plots.FIGURES)
    c4 = next((v for v in verdicts.get("paper", []) if v.claim == "C4"), None)
    caption = tuned_caption(tuned, c4.numbers.get("rms_e") if c4 else None)
    return "\n".join([README_BEGIN, verdict_table({**verdicts, "tuned": tuned.verdicts}), "", figs, "",
                      caption, "", tuned_figs, README_END])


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
    """Runs everything, then writes figures, metrics.json and REPORT.md into ``out``, the tuned
    presets' figures into ``out/tuned``.

    With ``readme``, also refreshes its verdict and robustness tables and copies the figures to
    docs/figures (the tuned ones to docs/figures/tuned). ``mc_runs = 0`` skips the Monte Carlo
    study. Returns the verdicts by column of :data:`COLUMNS` (each law, then "tuned").
    Nothing is written until every run is done, and the files of ``out`` appear together
    (:func:`flexjoint.files.staged`): Ctrl-C leaves the previous results as they were.
    """
    all_runs = {law: run_all(law=law, progress=progress) for law in LAWS}
    tuned = run_tuned(progress=progress)
    joints = joints_report.run_joints(progress=progress)
    diverged = [f"{law}/{n}: {r.message()}" for law, runs in {**all_runs, "tuned": tuned.runs}.items()
                for n, r in runs.items() if r.diverged]
    if diverged:
        raise SimulationDiverged(f"diverged runs: {'; '.join(diverged)}")
    verdicts = {law: claims.evaluate(runs) for law, runs in all_runs.items()}
    study = None
    if mc_runs:
        progress(f"Monte Carlo: {mc_runs} runs for each of {', '.join(STUDY)}")
        study = robustness_study(mc_runs)
    with staged(out) as stage:
        figures = [out / p.name for p in plots.paper_figures(all_runs["paper"], stage)]
        (stage / TUNED.name).mkdir()
        note = f"tuned gains (scenarios/{TUNED.name})"
        tuned.figures = [out / TUNED.name / p.name
                         for p in plots.paper_figures(tuned.runs, stage / TUNED.name, note=note)]
        metrics = {
            "runs": {law: {n: r.metrics() for n, r in runs.items()} for law, runs in all_runs.items()},
            "claims": {law: [v.__dict__ for v in vs] for law, vs in verdicts.items()},
            "tuned": {
                "runs": {n: {**r.metrics(), **limit_stats(r)} for n, r in tuned.runs.items()},
                "claims": [v.__dict__ for v in tuned.verdicts],
                **({"certificate": tuned.certificate} if tuned.certificate is not None else {}),
            },
        }
        if study:
            histogram(study, stage / "robustness.png")
            metrics["robustness"] = {label: r.summary() for label, r in study.items()}
        joints_report.figures(joints, stage, out)
        metrics["n_joints"] = joints_report.metrics(joints)
        strictjson.write(stage / "metrics.json", metrics)
        (stage / "REPORT.md").write_text(report(all_runs, verdicts, figures, study, tuned, joints))
    if readme is not None:
        _refresh_readme(readme, out, figures + joints.figures, verdicts, study, tuned)
    progress(f"wrote {', '.join(p.name for p in figures + joints.figures)}, metrics.json, REPORT.md to {out}, "
             f"the tuned figures to {out / TUNED.name}")
    return {**verdicts, "tuned": tuned.verdicts}


def _refresh_readme(readme: Path, out: Path, figures: list[Path], verdicts: dict, study: dict | None,
                    tuned: Tuned) -> None:
    """The README's tables from this reproduction, and its figures in docs/figures beside it
    (the tuned presets' in docs/figures/tuned)."""
    figure_dir = readme.parent / "docs" / "figures"
    (figure_dir / TUNED.name).mkdir(parents=True, exist_ok=True)
    for path in figures:
        shutil.copy(path, figure_dir / path.name)
    for path in tuned.figures:
        shutil.copy(path, figure_dir / TUNED.name / path.name)
    update_readme(readme, readme_block(verdicts, "docs/figures", tuned))
    if study:
        shutil.copy(out / "robustness.png", figure_dir / "robustness.png")
        update_readme(readme, robustness_block(study), ROBUST_BEGIN, ROBUST_END)
