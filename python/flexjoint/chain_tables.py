"""The tables of a chain scenario as the core reads them (``crates/flexjoint-core/src/schema``):
the robot (``robot_of``) and each joint as the one-link scenario whose controller and
disturbances the chain runs for it (``joint_scenario``). Used by the MuJoCo chain backend and
the chains' linear analysis."""

from __future__ import annotations

import copy

from . import _core

__all__ = ["GRAVITY", "JOINT_KEYS", "joint_scenario", "robot_of", "start_inertia"]

#: Keys of a ``[[joints]]`` table that describe the joint, its link and its transmission (the
#: rest of the table overrides the shared tables for that joint).
JOINT_KEYS = ("origin_xyz", "origin_rpy", "axis", "mass", "com", "inertia", "K", "D", "B")
#: The core's defaults of the joint keys that have one (docs/scenarios.md, "n joints").
_DEFAULTS = {"origin_xyz": [0.0, 0.0, 0.0], "origin_rpy": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0],
             "com": [0.0, 0.0, 0.0], "D": 0.0}
#: ``robot.gravity``'s default [m/s^2].
GRAVITY = [0.0, 0.0, -9.81]


def _joint(table: dict) -> dict:
    joint = {k: copy.deepcopy(v) for k, v in _DEFAULTS.items()}
    joint.update({k: copy.deepcopy(table[k]) for k in JOINT_KEYS if k in table})
    return joint


def robot_of(raw: dict) -> dict:
    """The robot as ``_core.chain_dynamics`` takes it (``gravity``, ``joints`` with every joint
    key, defaults filled in), from a chain scenario's tables."""
    gravity = (raw.get("robot") or {}).get("gravity", GRAVITY)
    return {"gravity": [float(g) for g in gravity], "joints": [_joint(t) for t in raw["joints"]]}


def _overlay(shared: dict, own: dict) -> dict:
    """``own``'s keys over ``shared``'s, tables overlaid key by key (the core's ``Overlay``:
    a list, such as a signal's terms, is replaced, not merged)."""
    out = copy.deepcopy(shared)
    for key, value in own.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _overlay(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _split(raw_scenario: dict) -> tuple[dict, list[dict]]:
    """The shared tables, and each joint's own tables without its joint keys."""
    shared = {k: v for k, v in raw_scenario.items() if k not in ("robot", "joints")}
    return shared, [{k: v for k, v in t.items() if k not in JOINT_KEYS} for t in raw_scenario["joints"]]


def start_inertia(raw_scenario: dict) -> list[list[float]]:
    """M(q(0)), the chain's inertia matrix at the initial configuration."""
    shared, tables = _split(raw_scenario)
    q0 = [float(_overlay(shared, t).get("initial", {}).get("q", 0.0)) for t in tables]
    zero = [0.0] * len(q0)
    return _core.chain_dynamics(robot_of(raw_scenario), q0, zero, zero, zero)["M"]


def joint_scenario(raw_scenario: dict, joint: int) -> dict:
    """Joint ``joint``'s one-link scenario, as the core reads it (``schema/joints.rs``): the
    shared tables overlaid by the joint's own tables, and ``[plant]`` M = M_ii(q(0)) (the
    chain's inertia matrix at the initial configuration), mgl = 0 (gravity is part of the DOB's
    lumped disturbance) and the joint's K, D, B. Its controller is the chain's controller of
    that joint (``flexjoint.Controller``), its disturbances the joint's."""
    shared, tables = _split(raw_scenario)
    m = start_inertia(raw_scenario)
    scenario = _overlay(shared, tables[joint])
    j = robot_of(raw_scenario)["joints"][joint]
    scenario["plant"] = {"M": float(m[joint][joint]), "mgl": 0.0, "K": float(j["K"]), "D": float(j["D"]), "B": float(j["B"])}
    return scenario
