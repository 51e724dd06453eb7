"""The grid search behind the seven-joint scenario's gains (docs/n_joints_sources.md, "Controller
gains"): every combination of the values below, one run each of scenarios/n_joints/seven_joint.toml
with those shared gains (the joints keep their B0 and d_max), printed as one line with how the run
ended and each joint's RMS error. Run: ``.venv/bin/python scripts/chain_gain_grid.py [Ts]``."""

from __future__ import annotations

import itertools
import sys

import numpy as np

import flexjoint

GRID = {
    "controller.idapbc.Kp": (300.0, 1000.0, 3000.0),
    "controller.idapbc.r4": (10.0, 100.0),
    "controller.link.kp": (0.0, 0.5),
    "controller.dob.cutoff": (10.0, 30.0),
    "controller.dob.enabled": (False, True),
    "controller.ismc.enabled": (False, True),
}


def main() -> None:
    ts = float(sys.argv[1]) if len(sys.argv) > 1 else 5e-4
    base = flexjoint.load_scenario("scenarios/n_joints/seven_joint.toml").with_values({"sim.Ts": ts})
    for values in itertools.product(*GRID.values()):
        setting = dict(zip(GRID, values))
        run = flexjoint.simulate(base.with_values(setting), log=False, progress=False)
        ending = "completed" if not run.diverged else f"diverged at {run.divergence['t']:.3g} s, joint {run.divergence['joint']}"
        short = {k.rsplit(".", 2)[-2] + "." + k.rsplit(".", 1)[-1]: v for k, v in setting.items()}
        print(short, ending, np.round(run.metrics()["rms_e"], 5), flush=True)


if __name__ == "__main__":
    main()
