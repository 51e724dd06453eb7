"""Figures leave the user's matplotlib backend alone: importing and saving select none."""

import os
import subprocess
import sys
from pathlib import Path

from conftest import PAPER

CHILD = r"""
import sys
import matplotlib
matplotlib.use("svg")  # a backend of the user's choosing, neither Agg nor the default
import flexjoint, flexjoint.plots, flexjoint.analysis, flexjoint.montecarlo
print(matplotlib.get_backend())
s = flexjoint.load_scenario(sys.argv[1]).with_values({"sim.T": 0.5, "sim.Ts": 1e-3, "sim.metrics_from": 0.25})
flexjoint.simulate(s).plot(path=sys.argv[2] + "/run.png")
flexjoint.analysis.bode_plots(flexjoint.analysis.analyze(s), sys.argv[2] + "/bode.png")
import matplotlib.pyplot as plt
print(matplotlib.get_backend(), len(plt.get_fignums()))
"""


def test_importing_and_saving_figures_keep_the_users_backend(tmp_path):
    import flexjoint

    here = str(Path(flexjoint.__file__).parents[1])  # the package under test, in the child too
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (here, os.environ.get("PYTHONPATH")) if p)}
    out = subprocess.run([sys.executable, "-c", CHILD, str(PAPER / "proposed_both.toml"), str(tmp_path)],
                         capture_output=True, text=True, env=env, check=True).stdout.split()
    assert out == ["svg", "svg", "0"], "backend after import; after saving two figures, and the figures left open"
    for name in ("run.png", "bode.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_figure_for_display_is_a_pyplot_figure(tmp_path):
    import matplotlib.pyplot as plt

    import flexjoint as fj

    s = fj.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.T": 0.5, "sim.Ts": 1e-3, "sim.metrics_from": 0.25})
    fig = fj.simulate(s).plot()
    try:
        assert fig.number in plt.get_fignums(), "plt.show() and notebooks find it"
    finally:
        plt.close(fig)
