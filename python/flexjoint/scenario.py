"""Scenario files: loading, validation and conversion for the core.

A scenario is a TOML file that sets everything a run needs — plant, the controller's nominal
model, each controller block and its parameters, sample period, horizon, reference and
disturbances. ``docs/scenarios.md`` lists every key. Unknown keys, wrong types and out-of-range
values raise :class:`ScenarioError` naming the key and what is allowed.
"""

from __future__ import annotations

import copy
import math
import numbers
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

#: Plant presets. ``paper``: Table 2 of the paper (units as in erratum E7).
PRESETS = {"paper": {"M": 0.441, "mgl": 41.16, "K": 100.0, "D": 1.232, "B": 0.55}}

#: Switching functions of the ISMC: the paper's sign, a boundary layer, super-twisting.
SWITCHING = ("sign", "sat", "super_twisting")

#: Largest trajectory log accepted, in samples (13 float64 columns each): about 2 GiB.
MAX_LOG_SAMPLES = 20_000_000
#: Most control periods one run may have (an hour at Ts = 1e-5 s fits).
MAX_STEPS = 1_000_000_000


class ScenarioError(ValueError):
    """A scenario key is missing, unknown, of the wrong type or out of range."""


@dataclass(frozen=True)
class Field:
    """One scenario key: its type, default (``REQUIRED`` if none), range check and meaning."""

    kind: str  # "float", "int", "bool", "str", "signal", "vary"
    default: Any
    check: Callable[[Any], bool] = lambda v: True
    allowed: str = ""
    doc: str = ""


REQUIRED = object()


def _finite(v):
    return math.isfinite(v)


def _positive(v):
    return math.isfinite(v) and v > 0


def _non_negative(v):
    return math.isfinite(v) and v >= 0


def _positive_bound(v):
    return v > 0  # NaN fails; inf is no bound


#: What flexjoint.Controller.step returns while a fault holds (control/guard.rs).
FAULT_POLICIES = ("hold", "zero", "ramp")


def _number(default, check=_finite, allowed="finite numbers", doc=""):
    return Field("float", default, check, allowed, doc)


def _physical(doc):
    return _number(REQUIRED, _positive, "finite numbers > 0", doc)


_PLANT_KEYS = {
    "M": _physical("link inertia [kg m^2]"),
    "mgl": _number(REQUIRED, _non_negative, "finite numbers >= 0", "gravity coefficient [N m]"),
    "K": _physical("joint stiffness [N m/rad]"),
    "D": _number(REQUIRED, _non_negative, "finite numbers >= 0", "joint damping [N m s/rad]"),
    "B": _physical("motor inertia [kg m^2]"),
}

SCHEMA: dict[str, dict[str, Field]] = {
    "": {
        "name": Field("str", "", doc="short identifier"),
        "description": Field("str", "", doc="one line for plots and reports"),
    },
    "plant": {
        "preset": Field("str", "paper", lambda v: v in PRESETS, ", ".join(PRESETS), "parameter preset"),
        **{k: Field(f.kind, None, f.check, f.allowed, f.doc + " (default: preset)") for k, f in _PLANT_KEYS.items()},
    },
    "model": {
        k: Field(f.kind, None, f.check, f.allowed, f.doc + f" of the controller's model (default: follows plant.{k})")
        for k, f in _PLANT_KEYS.items()
    },
    "sim": {
        "Ts": _number(1e-4, _positive, "finite numbers > 0", "control period [s]"),
        "substeps": Field("int", 1, lambda v: 1 <= v <= 10_000, "integers 1 ..= 10000", "RK4 steps per period"),
        "T": _number(10.0, _positive, "finite numbers > 0", "horizon [s]"),
        "decimate": Field("int", 1, lambda v: v >= 1, "integers >= 1", "log every n-th period"),
        "max_abs": _number(1e6, _positive, "finite numbers > 0", "a |state| or |tau_m| beyond this is divergence"),
        "metrics_from": _number(2.0, _non_negative, "finite numbers >= 0",
                                "start of the metrics window [s]; < sim.T (at most the last period's start)"),
        "backend": Field("str", "builtin", lambda v: v in ("builtin", "mujoco"), "builtin, mujoco",
                         "plant engine: the Rust core, or MuJoCo (docs/backends.md)"),
    },
    "initial": {k: _number(0.0, doc=f"{k}(0)") for k in ("q", "dq", "th", "dth")},
    "reference": {"q_d": Field("signal", 1.0, doc="link reference [rad]; a number is a step at t = 0")},
    "disturbance": {
        "tau_f": Field("signal", 0.0, doc="matched motor-side torque [N m]; a number is a constant"),
        "tau_ext": Field("signal", 0.0, doc="mismatched link-side torque [N m]; a number is a constant"),
    },
    "mismatch": {
        k: _number(1.0, _positive, "finite numbers > 0", f"physical {k} = plant.{k} x this factor; the model keeps plant.{k}")
        for k in ("M", "mgl", "K", "D", "B")
    },
    "sensor": {
        **{f"noise_{k}": _number(0.0, _non_negative, "finite numbers >= 0", f"std of Gaussian noise on {k} [{u}]")
           for k, u in (("q", "rad"), ("dq", "rad/s"), ("th", "rad"), ("dth", "rad/s"))},
        "counts_per_rev": Field("int", 0, lambda v: 0 <= v <= 2**31, "integers 0 ..= 2^31",
                                "encoder counts per revolution on q and th (0: exact angles)"),
        "delay": Field("int", 0, lambda v: 0 <= v <= 64, "integers 0 ..= 64", "measurement delay [control periods]"),
        "seed": Field("int", 0, lambda v: 0 <= v < 2**63, "integers 0 ..= 2^63 - 1", "seed of the noise generator"),
    },
    "friction": {
        "viscous": _number(0.0, _non_negative, "finite numbers >= 0", "viscous motor friction b_v [N m s/rad]"),
        "coulomb": _number(0.0, _non_negative, "finite numbers >= 0", "Coulomb motor friction F_c [N m]"),
        "speed": _number(0.01, _positive, "finite numbers > 0", "smoothing speed v_s of tanh [rad/s]"),
    },
    "actuator": {
        "tau_max": _number(None, _positive, "finite numbers > 0", "motor torque limit [N m] (default: none)"),
        "reference_rate": _number(2.0, _positive, "finite numbers > 0",
                                  "with tau_max: how fast the realisable reference returns to q_d after a clip "
                                  "[rad/s] (T-eq. 50)"),
    },
    "safety": {
        "policy": Field("str", "zero", lambda v: v in FAULT_POLICIES, ", ".join(FAULT_POLICIES),
                        "torque of flexjoint.Controller.step while a fault holds: hold (the last good torque), "
                        "zero, ramp (to zero at tau_rate_max); docs/deploy_faults.md"),
        **{f"max_{k}": _number(1e3, _positive_bound, "numbers > 0 (inf: no bound)",
                               f"a measured |{k}| beyond this is a bad measurement [{unit}]")
           for k, unit in (("q", "rad"), ("dq", "rad/s"), ("th", "rad"), ("dth", "rad/s"))},
        "time_tolerance": _number(0.5, lambda v: math.isfinite(v) and 0 <= v < 1, "finite numbers in [0, 1)",
                                  "largest |t - t_prev - Ts| accepted by a step, as a fraction of Ts"),
        "tau_rate_max": _number(None, _positive, "finite numbers > 0",
                                "rate limit on every torque flexjoint.Controller.step returns [N m/s] "
                                "(default: none; required by policy ramp)"),
    },
    "montecarlo": {
        "vary": Field("vary", [], doc="parameters drawn per run: a list of {key, dist, fraction}; key is a "
                      "real-valued key or a signal term's number, e.g. disturbance.tau_f[0].amplitude"),
        "error_bound": _number(0.1, _positive, "finite numbers > 0", "a run meets the bound if RMS e <= this [rad]"),
        "worst": Field("int", 5, lambda v: 0 <= v <= 100, "integers 0 ..= 100", "worst runs written out for replay"),
    },
    "controller": {
        "B0": _number(0.11, _positive, "finite numbers > 0", "desired motor inertia [kg m^2] (eq. 2)"),
        "gravity_ff": Field("bool", False, doc="add g(q_d)/K to the motor reference"),
    },
    "controller.link": {
        "kp": _number(1.0, _non_negative, "finite numbers >= 0", "proportional gain [rad/rad]"),
        "kd": _number(0.3, _non_negative, "finite numbers >= 0", "derivative gain [s]"),
    },
    "controller.dob": {
        "enabled": Field("bool", True),
        "order": Field("int", 2, lambda v: 1 <= v <= 6, "integers 1 ..= 6", "order m of Q(s)"),
        "cutoff": _number(50.0, _positive, "finite numbers > 0", "cut-off w of Q(s) [rad/s]"),
        "input": Field("str", "command", lambda v: v in ("command", "measured"), "command, measured",
                       "what the observer takes as link input"),
    },
    "controller.idapbc": {
        "law": Field("str", "paper", lambda v: v in ("paper", "matched"), "paper, matched", "motor law"),
        "Kp_prime": _number(-10.0, lambda v: math.isfinite(v) and v < 0, "finite numbers < 0", "eq. 27 [N m/rad]"),
        "Kd": _number(-5.0, lambda v: math.isfinite(v) and v <= 0, "finite numbers <= 0", "eq. 27 [N m s/rad]"),
        "Kf": _number(-5.0, lambda v: math.isfinite(v) and v <= 0, "finite numbers <= 0", "eq. 27 [N m/rad]"),
        "Kp": _number(10.0, _positive, "finite numbers > 0", "eq. 25 [N m/rad]"),
        "r4": _number(515.0, _non_negative, "finite numbers >= 0", "eq. 26 damping"),
        "r5": _number(0.0, _non_negative, "finite numbers >= 0", "eq. 26 damping (R_d PSD only for 0)"),
    },
    "controller.ismc": {
        "enabled": Field("bool", True),
        "d_max": _number(110.0, _non_negative, "finite numbers >= 0", "switching gain [N m] (eq. 34)"),
        "switching": Field("str", "sign", lambda v: v in SWITCHING, ", ".join(SWITCHING), "switching function"),
        "phi": _number(1.0, _positive, "finite numbers > 0", "boundary-layer width (sat)"),
        "k1": _number(1.65, _non_negative, "finite numbers >= 0", "super-twisting gain k1 (T-eq. 45)"),
        "k2": _number(110.0, _non_negative, "finite numbers >= 0", "super-twisting gain k2 [N m/s] (T-eq. 45)"),
    },
}

#: Keys of the idapbc table that belong to each law.
LAW_KEYS = {"paper": ("Kp_prime", "Kd", "Kf"), "matched": ("Kp", "r4", "r5")}

#: Shapes of a signal term (docs/scenarios.md, "Signals").
TERM_KINDS = ("constant", "step", "sine", "quintic")

_TERM_KEYS = {
    "kind": Field("str", REQUIRED, lambda v: v in TERM_KINDS, ", ".join(TERM_KINDS)),
    "amplitude": _number(REQUIRED),
    "omega": _number(0.0),
    "phase": _number(0.0),
    "t0": _number(0.0),
    "duration": _number(0.0, _non_negative, "finite numbers >= 0", "length of a quintic move [s] (> 0 for a quintic)"),
}


def _is_number(value: Any) -> bool:
    """A real number, Python's or numpy's (numpy.float32, numpy.int64, ...); never a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _is_integer(value: Any) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _type_ok(kind: str, value: Any) -> bool:
    if kind == "float":
        return _is_number(value)
    if kind == "int":
        return _is_integer(value)
    return isinstance(value, {"bool": bool, "str": str}[kind])


def _check_value(path: str, spec: Field, value: Any) -> Any:
    if not _type_ok(spec.kind, value):
        raise ScenarioError(f"{path}: expected {spec.kind}, got {type(value).__name__} {value!r}")
    # Plain Python numbers from here on: numpy scalars would not survive TOML or the core.
    if spec.kind == "float":
        value = float(value)
    elif spec.kind == "int":
        value = int(value)
    if not spec.check(value):
        raise ScenarioError(f"{path} = {value!r}: allowed values are {spec.allowed}")
    return value


def _signal(path: str, value: Any, number_kind: str) -> list[dict]:
    """A signal is a number (a step at 0 or a constant) or a list of term tables."""
    if _is_number(value):
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"{path} = {value!r}: allowed values are finite numbers")
        return [{"kind": number_kind, "amplitude": float(value), "omega": 0.0, "phase": 0.0, "t0": 0.0, "duration": 0.0}]
    if not isinstance(value, list):
        raise ScenarioError(f"{path}: expected a number or a list of terms, got {type(value).__name__}")
    if len(value) > 8:
        raise ScenarioError(f"{path}: {len(value)} terms; allowed: at most 8")
    terms = []
    for i, term in enumerate(value):
        where = f"{path}[{i}]"
        if not isinstance(term, dict):
            raise ScenarioError(f"{where}: expected a table like {{kind = \"sine\", amplitude = 1, omega = 5}}")
        terms.append(_table(where, term, _TERM_KEYS))
        if terms[-1]["kind"] == "sine" and "omega" not in term:
            raise ScenarioError(f"{where}.omega: missing (a sine needs its angular frequency [rad/s])")
        if terms[-1]["kind"] == "quintic" and not terms[-1]["duration"] > 0:
            raise ScenarioError(f"{where}.duration = {terms[-1]['duration']!r}: a quintic needs its duration; "
                                "allowed values are finite numbers > 0 [s]")
    return terms


#: Distributions of a Monte Carlo parameter: nominal x (1 + fraction U(-1, 1)), or nominal x
#: (1 + fraction N(0, 1)) with N truncated at 4 standard deviations (T-eq. 47).
DISTRIBUTIONS = ("uniform", "normal")

_VARY_KEYS = {
    "key": Field("str", REQUIRED, doc="parameter path, e.g. plant.K or disturbance.tau_f[0].amplitude"),
    "dist": Field("str", REQUIRED, lambda v: v in DISTRIBUTIONS, ", ".join(DISTRIBUTIONS)),
    "fraction": _number(REQUIRED, lambda v: math.isfinite(v) and 0 <= v < 1, "finite numbers in [0, 1)",
                        "half-width (uniform) or standard deviation (normal), relative to the nominal value"),
}


def _vary(path: str, value: Any) -> list[dict]:
    if not isinstance(value, list):
        raise ScenarioError(f"{path}: expected a list of tables like {{key = \"plant.K\", dist = \"uniform\", fraction = 0.2}}")
    out = [_table(f"{path}[{i}]", v, _VARY_KEYS) if isinstance(v, dict) else None for i, v in enumerate(value)]
    for i, v in enumerate(out):
        if v is None:
            raise ScenarioError(f"{path}[{i}]: expected a table like {{key = \"plant.K\", dist = \"uniform\", fraction = 0.2}}")
    keys = [v["key"] for v in out]
    duplicate = next((k for k in keys if keys.count(k) > 1), None)
    if duplicate:
        raise ScenarioError(f"{path}: {duplicate} appears twice")
    return out


def _table(path: str, given: dict, schema: dict[str, Field]) -> dict:
    unknown = sorted(set(given) - set(schema))
    if unknown:
        raise ScenarioError(f"{path + '.' if path else ''}{unknown[0]}: unknown key; allowed keys are {', '.join(schema)}")
    out = {}
    for key, spec in schema.items():
        where = f"{path}.{key}" if path else key
        if key not in given and spec.default is REQUIRED:
            raise ScenarioError(f"{where}: missing ({spec.doc or spec.allowed})")
        if key not in given and spec.kind != "signal":
            out[key] = spec.default
        elif spec.kind == "vary":
            out[key] = _vary(where, given[key])
        elif spec.kind == "signal":
            out[key] = _signal(where, given.get(key, spec.default), "step" if key == "q_d" else "constant")
        else:
            out[key] = _check_value(where, spec, given[key])
    return out


def _keys_of_table(table: str) -> list[str]:
    """The keys a table may hold: its values, then its sub-tables."""
    return list(SCHEMA[table]) + [t.rpartition(".")[2] for t in SCHEMA if t and t.rpartition(".")[0] == table]


def _split_tables(raw: dict) -> dict[str, dict]:
    """Flattens nested TOML tables into {"controller.dob": {...}, ...}; unknown keys are errors."""
    tables: dict[str, dict] = {name: {} for name in SCHEMA}

    def walk(prefix: str, node: dict):
        for key, value in node.items():
            path = f"{prefix}.{key}" if prefix else key
            if path in SCHEMA:
                if not isinstance(value, dict):
                    raise ScenarioError(f"{path}: expected a table (keys {', '.join(_keys_of_table(path))}), "
                                        f"got {type(value).__name__} {value!r}")
                walk(path, value)
            elif key in SCHEMA[prefix]:
                tables[prefix][key] = value
            else:
                raise ScenarioError(f"{path}: unknown key; allowed keys here are {', '.join(_keys_of_table(prefix))}")

    walk("", raw)
    return tables


#: Keys that fix the time grid or the plant engine: shared by all runs of a batch.
GRID_KEYS = ("sim.Ts", "sim.T", "sim.substeps", "sim.decimate", "sim.backend")
#: The signals, by path: their (table, key).
SIGNALS = {"reference.q_d": ("reference", "q_d"), "disturbance.tau_f": ("disturbance", "tau_f"),
           "disturbance.tau_ext": ("disturbance", "tau_ext")}
#: A number of a signal term: ``disturbance.tau_f[1].amplitude``; without an index, term 0.
TERM_PATH = re.compile(r"^(reference\.q_d|disturbance\.tau_f|disturbance\.tau_ext)(?:\[(\d+)\])?\.(\w+)$")
_TERM_NUMBERS = ("amplitude", "omega", "phase", "t0", "duration")


#: Tables whose numbers a simulation run does not read: a study's settings, the checks of the
#: per-step controller (``safety``).
_STUDY_TABLES = ("montecarlo", "safety")


def _number_keys(table: str) -> list[str]:
    return [k for k, f in SCHEMA.get(table, {}).items() if f.kind in ("float", "int")]


def _term_field(data: dict, match: re.Match, where: str) -> Field:
    signal, index, key = match.group(1), int(match.group(2) or 0), match.group(3)
    if key not in _TERM_NUMBERS:
        raise ScenarioError(f"{where}: a signal term's numbers are {', '.join(_TERM_NUMBERS)}")
    table, name = SIGNALS[signal]
    terms = data[table][name]
    if index >= len(terms):
        raise ScenarioError(f"{where}: {signal} has {len(terms)} term(s); term {index} does not exist "
                            f"(allowed indices 0 ..= {len(terms) - 1})")
    return _TERM_KEYS[key]


def _check_key_is_used(data: dict, path: str, where: str) -> None:
    """Refuses a number the scenario's composition never reads (a disabled block, the other law)."""
    table, _, name = path.rpartition(".")
    if table == "controller.dob" and not data["controller.dob"]["enabled"]:
        raise ScenarioError(f"{where}: controller.dob.enabled is false in this scenario")
    if table == "controller.ismc" and not data["controller.ismc"]["enabled"]:
        raise ScenarioError(f"{where}: controller.ismc.enabled is false in this scenario")
    if path == "controller.ismc.phi" and data["controller.ismc"]["switching"] != "sat":
        raise ScenarioError(f"{where}: phi is used only with controller.ismc.switching = 'sat'")
    if path in ("controller.ismc.k1", "controller.ismc.k2") and data["controller.ismc"]["switching"] != "super_twisting":
        raise ScenarioError(f"{where}: {name} is used only with controller.ismc.switching = 'super_twisting'")
    if table == "controller.idapbc":
        law = data["controller.idapbc"]["law"]
        if name not in LAW_KEYS[law]:
            raise ScenarioError(f"{where}: not a gain of law {law!r}; its gains are {', '.join(LAW_KEYS[law])}")


def number_field(data: dict, path: str, where: str) -> Field:
    """The Field of a number that the runs of a batch may change: a scenario key (``plant.K``) or
    a signal term's number (``disturbance.tau_f[0].amplitude``), after checking that the validated
    scenario ``data`` has it and uses it. Errors start with ``where``."""
    if path in GRID_KEYS:
        raise ScenarioError(f"{where}: the time grid and backend are shared by the runs of an override batch; "
                            "pass a list of scenarios to vary them")
    match = TERM_PATH.match(path)
    if match:
        return _term_field(data, match, where)
    table, _, name = path.rpartition(".")
    if table not in SCHEMA or table in _STUDY_TABLES:
        tables = [t for t in SCHEMA if _number_keys(t) and t not in _STUDY_TABLES]
        raise ScenarioError(f"{where}: unknown key; allowed are keys of {', '.join(tables)}, "
                            "or a signal term's number such as disturbance.tau_f[0].amplitude")
    if name not in SCHEMA[table]:
        raise ScenarioError(f"{where}: unknown key; the numbers of {table or 'the top level'} are "
                            f"{', '.join(_number_keys(table)) or 'none'}")
    spec = SCHEMA[table][name]
    if spec.kind not in ("float", "int"):
        raise ScenarioError(f"{where}: {path} is a {spec.kind}, not a number; pass a list of scenarios to vary it")
    _check_key_is_used(data, path, where)
    return spec


def number_value(data: dict, path: str) -> float | None:
    """The value of a path :func:`number_field` accepts, in the validated ``data``; None if unset
    (``actuator.tau_max`` without a limit). The model's keys give the effective model."""
    match = TERM_PATH.match(path)
    if match:
        table, name = SIGNALS[match.group(1)]
        return float(data[table][name][int(match.group(2) or 0)][match.group(3)])
    table, _, name = path.rpartition(".")
    value = effective_model(data)[name] if table == "model" else data[table][name]
    return None if value is None else float(value)


def _check_vary_keys(data: dict) -> None:
    """Every ``montecarlo.vary`` key must be a number of this scenario that a run can change."""
    for i, entry in enumerate(data["montecarlo"]["vary"]):
        key = entry["key"]
        where = f"montecarlo.vary[{i}].key = {key!r}"
        spec = number_field(data, key, where)
        if spec.kind == "int":
            raise ScenarioError(f"{where}: an integer key; allowed are real-valued keys "
                                "(a draw nominal x (1 + fraction x noise) is not an integer)")
        if number_value(data, key) is None:
            raise ScenarioError(f"{where}: not set in this scenario; give it a nominal value to vary it")


def effective_model(data: dict) -> dict:
    """The controller's nominal model: each ``model`` key the scenario sets, else the plant's value."""
    return {k: data["plant"][k] if data["model"][k] is None else data["model"][k] for k in _PLANT_KEYS}


def validate(raw: dict) -> dict:
    """Checks a raw scenario mapping and returns it complete, with every default filled in.

    The ``model`` keys the scenario does not set stay None: the controller's model follows the
    plant there (:func:`effective_model`), also after the plant changes (``with_values``), and
    :meth:`Scenario.to_toml_dict` does not write them out.
    """
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario: expected a table, got {type(raw).__name__}")
    tables = _split_tables(raw)
    law = tables["controller.idapbc"].get("law", "paper")
    if isinstance(law, str) and law in LAW_KEYS:  # a law of the wrong type is reported by _table
        other = [k for k in tables["controller.idapbc"] if k in sum(LAW_KEYS.values(), ()) and k not in LAW_KEYS[law]]
        if other:
            raise ScenarioError(
                f"controller.idapbc.{other[0]}: not a gain of law {law!r}; its gains are {', '.join(LAW_KEYS[law])}")
    out = {name: _table(name, given, SCHEMA[name]) for name, given in tables.items()}
    plant = dict(PRESETS[out["plant"]["preset"]])
    plant.update({k: v for k, v in out["plant"].items() if k in _PLANT_KEYS and v is not None})
    out["plant"] = {"preset": out["plant"]["preset"], **plant}
    _check_consistency(out)
    _check_vary_keys(out)
    return out


def metrics_from_limit(sim: dict) -> float:
    """The latest start of the metrics window that still holds a control period: the start of the
    last period, (steps - 1) Ts [s]."""
    return (round(sim["T"] / sim["Ts"]) - 1) * sim["Ts"]


def _check_consistency(s: dict) -> None:
    sim = s["sim"]
    steps = round(sim["T"] / sim["Ts"])
    if sim["Ts"] > sim["T"]:
        raise ScenarioError(f"sim.Ts = {sim['Ts']!r}: allowed values are <= sim.T = {sim['T']!r}")
    if steps > MAX_STEPS:
        raise ScenarioError(f"sim.T / sim.Ts = {steps:.3g} periods: allowed at most {MAX_STEPS:.0e}")
    if sim["metrics_from"] > metrics_from_limit(sim):
        raise ScenarioError(metrics_from_error("sim.metrics_from", sim["metrics_from"], sim))
    if s["safety"]["policy"] == "ramp" and s["safety"]["tau_rate_max"] is None:
        raise ScenarioError("safety.policy = 'ramp': needs safety.tau_rate_max, the rate of the ramp [N m/s]")
    if s["controller.dob"]["enabled"] and not effective_model(s)["D"] > 0:
        raise ScenarioError("model.D = 0 with controller.dob.enabled: allowed values are > 0 (G_n^-1 is improper for D = 0)")


def metrics_from_error(where: str, value: float, sim: dict) -> str:
    """Why a metrics window starting at ``value`` would hold no data (its metrics would all be NaN)."""
    return (f"{where} = {value!r}: allowed values are < sim.T = {sim['T']!r}, at most {metrics_from_limit(sim):.10g} "
            "(the start of the last control period), so that the metrics window holds data")


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. ``data`` holds every table with its defaults filled in, except the
    ``model`` keys the scenario does not set: those are None, the controller's model follows the
    plant there (``model`` and ``get("model.K")`` give the effective values)."""

    data: dict
    path: Path | None = field(default=None, compare=False)

    @property
    def name(self) -> str:
        return self.data[""]["name"] or (self.path.stem if self.path else "scenario")

    @property
    def description(self) -> str:
        return self.data[""]["description"]

    @property
    def steps(self) -> int:
        return round(self.data["sim"]["T"] / self.data["sim"]["Ts"])

    @property
    def model(self) -> dict:
        """The controller's nominal model M, mgl, K, D, B: the ``model`` keys set, else the plant's."""
        return effective_model(self.data)

    def get(self, key: str) -> Any:
        """A value by dotted path, e.g. ``"controller.dob.cutoff"``; ``model.*`` is the effective model."""
        table, _, name = key.rpartition(".")
        if table not in self.data or name not in self.data[table]:
            raise ScenarioError(f"{key}: unknown key")
        return self.model[name] if table == "model" else self.data[table][name]

    def with_values(self, values: dict[str, Any]) -> "Scenario":
        """A copy with some keys changed (dotted paths), validated again.

        Numbers may be numpy scalars; None unsets a key whose default is none. The controller's model follows a changed ``plant.*`` key
        unless this scenario sets the ``model.*`` key itself, as when the file says so.
        """
        raw = self.to_toml_dict()
        for key, value in values.items():
            table, _, name = key.rpartition(".")
            if table not in SCHEMA or name not in SCHEMA[table]:
                raise ScenarioError(f"{key}: unknown key")
            node = raw
            for part in [p for p in table.split(".") if p]:
                node = node.setdefault(part, {})
            if value is None and SCHEMA[table][name].default is None:
                node.pop(name, None)  # None unsets a key whose default is none (actuator.tau_max)
            else:
                node[name] = value
        idapbc = raw.get("controller", {}).get("idapbc", {})
        law = idapbc.get("law", "paper")
        for key in sum(LAW_KEYS.values(), ()):
            if isinstance(law, str) and law in LAW_KEYS and key not in LAW_KEYS[law] \
                    and f"controller.idapbc.{key}" not in values:
                idapbc.pop(key, None)  # a change of law drops the other law's gains
        return Scenario(validate(raw), self.path)

    def to_toml_dict(self) -> dict:
        """The scenario as nested tables, as a TOML file would hold it (the model keys the scenario
        does not set are left out, so that the model keeps following the plant)."""
        raw: dict = {}
        law = self.data["controller.idapbc"]["law"]
        for table, values in self.data.items():
            given = {key: copy.deepcopy(value) for key, value in values.items() if value is not None
                     and not (table == "controller.idapbc" and key in sum(LAW_KEYS.values(), ())
                              and key not in LAW_KEYS[law])}
            if not given:
                continue  # a table with nothing set (no model keys, no torque limit) is left out
            node = raw
            for part in [p for p in table.split(".") if p]:
                node = node.setdefault(part, {})
            node.update(given)
        return raw

    def to_core(self) -> dict:
        """The flat dict the Rust core reads."""
        s = self.data
        c, law = s["controller"], s["controller.idapbc"]["law"]
        dob, ismc = s["controller.dob"], s["controller.ismc"]
        sensor, friction = s["sensor"], s["friction"]
        noise = [sensor[f"noise_{k}"] for k in ("q", "dq", "th", "dth")]
        ideal_sensor = not any(noise) and sensor["counts_per_rev"] == 0 and sensor["delay"] == 0
        return {
            "plant": {k: s["plant"][k] * s["mismatch"][k] for k in _PLANT_KEYS},
            "sensor": None if ideal_sensor else {
                "noise_std": noise, "counts_per_rev": sensor["counts_per_rev"], "delay": sensor["delay"],
                "seed": sensor["seed"]},
            "friction": dict(friction) if friction["viscous"] or friction["coulomb"] else None,
            "model": self.model,
            "sim": {
                "Ts": s["sim"]["Ts"], "substeps": s["sim"]["substeps"], "steps": self.steps,
                "x0": [s["initial"][k] for k in ("q", "dq", "th", "dth")],
                "max_abs": s["sim"]["max_abs"], "window_start": s["sim"]["metrics_from"],
            },
            "controller": {
                "B0": c["B0"], "gravity_ff": c["gravity_ff"],
                "kp": s["controller.link"]["kp"], "kd": s["controller.link"]["kd"],
                "dob": ({"order": dob["order"], "cutoff": dob["cutoff"], "input": dob["input"]}
                        if dob["enabled"] else None),
                "law": law,
                "gains": {k: s["controller.idapbc"][k] for k in LAW_KEYS[law]},
                "ismc": ({k: ismc[k] for k in ("d_max", "switching", "phi", "k1", "k2")}
                         if ismc["enabled"] else None),
                "tau_max": s["actuator"]["tau_max"], "reference_rate": s["actuator"]["reference_rate"],
            },
            "safety": {
                "policy": s["safety"]["policy"], "time_tolerance": s["safety"]["time_tolerance"],
                "max_abs_state": [s["safety"][f"max_{k}"] for k in ("q", "dq", "th", "dth")],
                "tau_rate_max": s["safety"]["tau_rate_max"],
            },
            "reference": s["reference"]["q_d"],
            "tau_f": s["disturbance"]["tau_f"],
            "tau_ext": s["disturbance"]["tau_ext"],
        }


def _read_text(path: Path) -> str:
    """The file's text as UTF-8 (what TOML requires); every reason it cannot be read is a
    ScenarioError naming the path."""
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a directory; expected a scenario TOML file") from None
    except PermissionError:
        raise ScenarioError(f"{path}: permission denied; the scenario file cannot be read") from None
    except OSError as e:
        raise ScenarioError(f"{path}: cannot be read: {e.strerror or e}") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ScenarioError(f"{path}: not UTF-8 text (byte 0x{data[e.start]:02x} at offset {e.start}); "
                            "a scenario file must be saved as UTF-8") from None


def load_scenario(path: str | Path) -> Scenario:
    """Reads and validates a scenario TOML file.

    Raises
    ------
    ScenarioError
        If the file cannot be read (missing, a directory, no permission, not UTF-8) or parsed, or
        a key is unknown, mistyped or out of range; the message names the file and the key.
    """
    path = Path(path)
    try:
        raw = tomllib.loads(_read_text(path))
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{path}: not valid TOML: {e}") from None
    try:
        return Scenario(validate(raw), path)
    except ScenarioError as e:
        raise ScenarioError(f"{path}: {e}") from None


def as_scenario(scenario: "Scenario | str | Path") -> Scenario:
    """A Scenario as it is, or the scenario file at a path."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, Path)):
        return load_scenario(scenario)
    raise TypeError(f"scenario: expected a Scenario or a path to a TOML file, got {type(scenario).__name__}")


def scenario_from_dict(raw: dict) -> Scenario:
    """Validates a scenario given as nested dicts (the TOML structure)."""
    return Scenario(validate(copy.deepcopy(raw)))


def schema_markdown() -> str:
    """The key reference of docs/scenarios.md, generated from :data:`SCHEMA`."""
    lines = ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    for table, fields in SCHEMA.items():
        for key, spec in fields.items():
            default = "required" if spec.default is REQUIRED else ("—" if spec.default is None else repr(spec.default))
            name = f"{table}.{key}" if table else key
            lines.append(f"| `{name}` | {spec.kind} | {default} | {spec.allowed or 'any'} | {spec.doc} |")
    return "\n".join(lines)
