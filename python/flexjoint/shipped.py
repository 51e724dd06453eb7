"""The scenarios that ship with the package, found inside it wherever it is installed:
``paper`` (the paper's Section IV) and ``robustness`` (the Monte Carlo study).

In the repository they live in ``scenarios/`` at the top, where the README points;
``python/flexjoint/scenarios`` links there, and the wheel carries them as package data
(``[tool.maturin] include`` in pyproject.toml), so that ``flexjoint reproduce`` needs no checkout.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def shipped_scenarios(group: str) -> Path:
    """The folder of one group of shipped scenarios, e.g. ``shipped_scenarios("paper")``."""
    # A package with a compiled extension is installed as plain files (never imported from a
    # zip), so its resources are real paths.
    return Path(resources.files("flexjoint").joinpath("scenarios", group))
