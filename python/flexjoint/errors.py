"""The error of a bad scenario, in a module of its own so that the one-link and the chain
scenarios (:mod:`flexjoint.scenario`, :mod:`flexjoint.chain`) raise the same one."""


class ScenarioError(ValueError):
    """A scenario key is missing, unknown, of the wrong type or out of range."""
