"""Figures: one run's signals, and the paper's Figs. 3-8 re-drawn from the Section IV runs.

The user's matplotlib backend is left alone (importing this module selects none, so notebooks
and GUIs keep theirs). A figure that is only saved is drawn on a ``matplotlib.figure.Figure``
outside pyplot, which needs no display and leaves no figure open; one that is returned for
display is a pyplot figure on whatever backend is in use.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .envelope import envelope
from .names import UNITS

LABELS = {
    "idapbc_none": "IDA-PBC, no disturbance",
    "idapbc_matched": "IDA-PBC",
    "idapbc_mismatched": "IDA-PBC",
    "idapbc_both": "IDA-PBC",
    "proposed_matched": "proposed",
    "proposed_mismatched": "proposed",
    "proposed_both": "proposed",
    "ismc_nodob_mismatched": "ISMC without DOB",
}


def new_figure(path=None, **kwargs):
    """A figure to draw on: detached from pyplot if it is to be saved to ``path`` (no display
    needed, nothing left open), a pyplot figure if it is returned for display (``path`` None)."""
    if path is not None:
        from matplotlib.figure import Figure

        return Figure(**kwargs)
    import matplotlib.pyplot as plt

    return plt.figure(**kwargs)


def finish_frequency_plot(fig, axes, title: str, path, dpi: int = 110):
    """Frequency axes' label, grid and legend, the figure's title; saved to ``path``."""
    for ax in axes:
        ax.set_xlabel("omega [rad/s]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path


def _save(fig, path):
    fig.tight_layout()
    if path is not None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
    return fig


def _finish_run(fig, axes, result, path):
    """A run's figure, one column of panels: time axis, the scenario as title, how a run that
    stopped early ended; saved to ``path`` if given."""
    axes[-1, 0].set_xlabel("t [s]")
    axes[0, 0].set_title(result.scenario.description or result.scenario.name, fontsize=9)
    if result.diverged:
        axes[0, 0].text(0.02, 0.9, result.message(), transform=axes[0, 0].transAxes, color="red", fontsize=8)
    return _save(fig, path)


def plot_result(result, panels, path=None):
    """One panel per item of ``panels`` against time; an item is a signal name or a tuple of
    names that share a panel (and a unit)."""
    panels = [(p,) if isinstance(p, str) else tuple(p) for p in panels]
    fig = new_figure(path, figsize=(8, 2.0 * len(panels)))
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)
    t = result["t"]
    for ax, names in zip(axes[:, 0], panels):
        for name in names:
            ax.plot(*envelope(t, result[name]), label=name, lw=0.8)  # a long run as its envelope
        ax.set_ylabel(f"{', '.join(names)} [{UNITS[names[0]]}]", fontsize=8)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    return _finish_run(fig, axes, result, path)


def plot_joints(result, signals, path=None):
    """A chain's run: one panel per signal of ``signals`` (``e`` for the tracking error), every
    joint in it."""
    fig = new_figure(path, figsize=(8, 2.2 * len(signals)))
    axes = fig.subplots(len(signals), 1, sharex=True, squeeze=False)
    t = result["t"]
    for ax, signal in zip(axes[:, 0], signals):
        for joint in range(result.n_joints):
            ax.plot(*envelope(t, result[f"{signal}[{joint}]"]), label=f"joint {joint}", lw=0.8)
        ax.set_ylabel(f"{signal} [{UNITS[signal]}]", fontsize=8)
        ax.legend(loc="upper right", fontsize=7, ncol=min(result.n_joints, 4))
        ax.grid(alpha=0.3)
    return _finish_run(fig, axes, result, path)


def joint_errors(runs: dict, title: str, path=None):
    """The tracking error of each joint (one panel per joint) under several controllers
    (``runs``: label -> ChainResult)."""
    n = next(iter(runs.values())).n_joints
    fig = new_figure(path, figsize=(8, 1.6 * n + 0.8))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    for joint, ax in enumerate(axes[:, 0]):
        for label, run in runs.items():
            ax.plot(*envelope(run["t"], run.e(joint)), label=label, lw=0.8)
        ax.set_ylabel(f"e[{joint}] [rad]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=7, ncol=len(runs))
    axes[0, 0].set_title(title, fontsize=9)
    axes[-1, 0].set_xlabel("t [s]")
    return _save(fig, path)


def _errors(runs, names, title, path):
    fig = new_figure(path, figsize=(7, 3.2))
    ax = fig.subplots()
    for name in names:
        ax.plot(runs[name]["t"], runs[name].e, label=LABELS.get(name, name), lw=0.9)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("e = q - q_d [rad]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def fig3(runs, path):
    return _errors(runs, ["idapbc_none", "idapbc_matched", "proposed_matched"],
                   "Fig. 3: error, matched disturbance tau_f = 100 sin 5t", path)


def fig4(runs, path):
    return _errors(runs, ["proposed_mismatched", "idapbc_mismatched"],
                   "Fig. 4: error, mismatched disturbance tau_ext = 10 sin 5t", path)


def fig5(runs, path):
    r = runs["proposed_mismatched"]
    fig = new_figure(path, figsize=(7, 3.2))
    ax = fig.subplots()
    ax.plot(r["t"], r["th_d"], label="th_d (motor reference)", lw=1.0)
    ax.plot(r["t"], r["th"], label="th (motor angle)", lw=0.9, ls="--")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[rad]")
    ax.set_title("Fig. 5: motor reference and motor angle, proposed, mismatched disturbance", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)


def fig6(runs, path):
    return _errors(runs, ["proposed_both", "idapbc_both"], "Fig. 6: error, both disturbances", path)


def fig7(runs, path):
    r = runs["proposed_both"]
    fig = new_figure(path, figsize=(9, 3.2))
    ax, zoom = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 1]})
    ax.plot(r["t"], r["tau_m"], lw=0.3)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tau_m [N m]")
    ax.set_title("Fig. 7: motor torque, proposed, both disturbances", fontsize=10)
    ax.grid(alpha=0.3)
    near = (r["t"] >= 5.0) & (r["t"] <= 5.01)
    zoom.plot(r["t"][near], r["tau_m"][near], lw=0.6, marker=".", ms=2)
    zoom.set_xlabel("t [s]")
    zoom.set_title("zoom: 10 ms", fontsize=9)
    zoom.grid(alpha=0.3)
    return _save(fig, path)


def link_row_of_s(result) -> np.ndarray:
    """Row 2 of the vector s = x - z (eq. 29): q' - z2 with z2' = F2(x) = tau/M (eq. 30)."""
    m = result.scenario.get("model.M")
    t, dq, tau = result["t"], result["dq"], result["tau"]
    z2 = dq[0] + np.concatenate([[0.0], np.cumsum(np.diff(t) * tau[:-1] / m)])
    return dq - z2


def fig8(runs, path):
    names = ["proposed_matched", "proposed_mismatched", "ismc_nodob_mismatched"]
    labels = ["proposed, matched", "proposed, mismatched", "ISMC without DOB, mismatched"]
    fig = new_figure(path, figsize=(7, 5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    for name, label in zip(names, labels):
        top.plot(runs[name]["t"], runs[name]["sigma"], label=label, lw=0.4, alpha=0.8)
        bottom.plot(runs[name]["t"], link_row_of_s(runs[name]), label=label, lw=0.9)
    top.set_ylabel("sigma = s^T G")
    top.set_title("Fig. 8: sliding function (top) and the link-velocity row of s (bottom, E8)", fontsize=10)
    bottom.set_ylabel("s_2 = q' - z_2 [rad/s]")
    bottom.set_xlabel("t [s]")
    for ax in (top, bottom):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    return _save(fig, path)


FIGURES = {"fig3": fig3, "fig4": fig4, "fig5": fig5, "fig6": fig6, "fig7": fig7, "fig8": fig8}


def paper_figures(runs, out: Path, note: str | None = None) -> list[Path]:
    """Writes fig3.png ... fig8.png into ``out``; returns their paths. A ``note`` is added under
    each figure's title (e.g. which presets the runs come from)."""
    paths = []
    for name, draw in FIGURES.items():
        path = out / f"{name}.png"
        if note:
            fig = draw(runs, None)
            ax = fig.axes[0]
            ax.set_title(f"{ax.get_title()}\n{note}", fontsize=ax.title.get_fontsize())
            _save(fig, path)
        else:
            draw(runs, path)
        paths.append(path)
    return paths
