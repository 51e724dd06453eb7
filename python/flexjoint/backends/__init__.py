"""Plant backends: other engines that integrate the plant while the project's controller runs.

The built-in simulator (``sim.backend = "builtin"``) runs the whole loop in the Rust core. A
backend here integrates the plant itself and calls :class:`flexjoint.Controller` once per
period, holding its torque (zero-order hold), exactly as a hardware loop would:

- ``mujoco``: the flexible joint as a MuJoCo model (:mod:`flexjoint.backends.mujoco`).

``docs/backends.md`` describes them and how they are validated.
"""

from __future__ import annotations

from .loop import Plant, run_loop

BACKENDS = ("builtin", "mujoco")


def simulate_with_backend(scenario, log: bool = True):
    """Runs ``scenario`` with the plant backend its ``sim.backend`` names (not ``builtin``).

    Returns
    -------
    SimulationResult
        The same columns and metrics as the built-in simulator.
    """
    name = scenario.get("sim.backend")
    if name == "mujoco":
        from .mujoco import MujocoPlant

        return run_loop(scenario, MujocoPlant(scenario), log=log)
    raise ValueError(f"sim.backend = {name!r}: allowed values are {', '.join(BACKENDS)}")


__all__ = ["BACKENDS", "Plant", "run_loop", "simulate_with_backend"]
