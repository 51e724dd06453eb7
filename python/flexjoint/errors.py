"""The errors of a bad scenario and of a run that stopped early, in a module of their own so that
the one-link and the chain scenarios and results (:mod:`flexjoint.scenario`,
:mod:`flexjoint.result`, :mod:`flexjoint.chain`) raise the same ones."""


class ScenarioError(ValueError):
    """A scenario key is missing, unknown, of the wrong type or out of range."""


class SimulationDiverged(RuntimeError):
    """Raised by ``check()`` of a result when a run stopped early."""
