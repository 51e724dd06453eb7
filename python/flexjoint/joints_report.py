"""The n-joint scenarios of ``scenarios/n_joints`` in the reproduction: each robot under the
proposed controller and both baselines (the same scenario with the ISMC off, "IDA-PBC", and
with the DOB off, "ISMC without DOB"), a figure of every joint's tracking error, and the
metrics joint by joint for metrics.json and REPORT.md."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from . import plots
from .api import simulate
from .chain import ChainResult
from .scenario import load_scenario
from .shipped import shipped_scenarios

N_JOINTS = shipped_scenarios("n_joints")
#: Controller label -> the shared keys that make it from the scenario's proposed controller.
CONTROLLERS = {
    "proposed": {},
    "IDA-PBC": {"controller.ismc.enabled": False},
    "ISMC without DOB": {"controller.dob.enabled": False},
}
#: The metrics the report's tables show, joint by joint.
SHOWN = ("rms_e", "max_e", "peak_tau_m")


@dataclass
class JointRuns:
    """Every n-joint scenario's runs: scenario name -> controller label -> result."""

    runs: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)


def run_joints(scenario_dir: Path = N_JOINTS, progress=None) -> JointRuns:
    """Runs every scenario of ``scenario_dir`` under each of :data:`CONTROLLERS`. A baseline
    that diverges is a result (its row says so), not an error."""
    out = JointRuns()
    for path in sorted(scenario_dir.glob("*.toml")):
        scenario = load_scenario(path)
        out.runs[scenario.name] = {}
        for label, values in CONTROLLERS.items():
            run = simulate(scenario.with_values(values) if values else scenario)
            out.runs[scenario.name][label] = run
            if progress:
                progress(f"{scenario.name} ({scenario.n_joints} joints), {label}: {run.message()}")
    return out


def figures(joints: JointRuns, stage: Path, folder: Path) -> list[Path]:
    """One figure per scenario, every joint's error under each controller that completed;
    returns their paths under ``folder`` (where ``stage`` will be moved)."""
    paths = []
    for name, runs in joints.runs.items():
        done = {label: r for label, r in runs.items() if not r.diverged}
        scenario = next(iter(runs.values())).scenario
        title = f"{name} ({scenario.n_joints} joints, both disturbances): e = q - q_d per joint"
        plots.joint_errors(done, title, stage / f"joints_{name}.png")
        paths.append(folder / f"joints_{name}.png")
    joints.figures = paths
    return paths


def metrics(joints: JointRuns) -> dict:
    """For metrics.json: scenario -> controller -> metric -> one value per joint (and the
    divergence, if any)."""
    return {name: {label: {**r.metrics(), "divergence": r.divergence} for label, r in runs.items()}
            for name, runs in joints.runs.items()}


def _row(label: str, run: ChainResult) -> str:
    if run.diverged:
        d = run.divergence
        return f"| {label} | diverged at t = {d['t']:.3g} s (joint {d['joint']}, {d['signal']}) |" + " |" * (len(SHOWN) - 1)
    m = run.metrics()
    cells = [", ".join(f"{v:.3g}" for v in m[name]) for name in SHOWN]
    return f"| {label} | " + " | ".join(cells) + " |"


def section(joints: JointRuns) -> list[str]:
    """REPORT.md's section on the n-joint robots."""
    lines = ["## Robots with n flexible joints", "",
             "The scenarios of `scenarios/n_joints/` (values and sources in `docs/n_joints_sources.md`), each "
             "under the proposed controller and the two baselines (the same files with `controller.ismc.enabled = "
             "false` and `controller.dob.enabled = false`). One controller per joint (docs/theory.md, \"n joints\"); "
             "the gains are the files' (docs/n_joints_sources.md, \"Controller gains\"), not tuned. Each cell lists the joints in order, base to tip.", ""]
    for name, runs in joints.runs.items():
        scenario = next(iter(runs.values())).scenario
        lines += [f"### {name}: {scenario.description}", "",
                  "| controller | " + " | ".join(f"{m} per joint" for m in SHOWN) + " |",
                  "|---|" + "---|" * len(SHOWN)]
        lines += [_row(label, run) for label, run in runs.items()]
        lines += ["", f"![joints_{name}](joints_{name}.png)", ""]
    return lines
