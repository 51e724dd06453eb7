"""``flexjoint.analyze``: the linear analysis of a one-link scenario (:mod:`flexjoint.analysis`)
or of a robot with n joints (:mod:`flexjoint.chain_analysis`, which builds on the first)."""

from __future__ import annotations

from .analysis import Analysis
from .analysis import analyze as analyze_one_link
from .chain import ChainScenario
from .chain_analysis import ChainAnalysis, analyze_chain
from .scenario import Scenario


def analyze(scenario: Scenario | ChainScenario) -> Analysis | ChainAnalysis:
    """Linearises ``scenario``'s closed loop (ISMC off) and computes its poles, margins and
    disturbance gains; simulates nothing.

    A one-link scenario gives an :class:`~flexjoint.analysis.Analysis` (margins at the motor
    reference, docs/theory.md, "Linear analysis"); a scenario with ``[[joints]]`` a
    :class:`~flexjoint.chain_analysis.ChainAnalysis` (MIMO and loop-at-a-time margins at the
    motor torques, gains between every joint's disturbances and errors; "n joints: linear
    analysis").
    """
    if isinstance(scenario, ChainScenario):
        return analyze_chain(scenario)
    return analyze_one_link(scenario)
