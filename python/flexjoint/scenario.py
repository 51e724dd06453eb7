"""Scenario files: loading, validation and the plain view Python works with.

A scenario is a TOML file that sets everything a run needs — plant, the controller's nominal
model, each controller block and its parameters, sample period, horizon, reference and
disturbances. ``docs/scenarios.md`` lists every key. The keys, their types, allowed values,
defaults and docs are the core's schema (``crates/flexjoint-core/src/schema.rs``, through
``flexjoint._core.schema``), and the core's reader checks a scenario (docs/architecture.md):
unknown keys, wrong types and out-of-range values raise :class:`ScenarioError` naming the key and
what is allowed, the same from Python as from the C ABI.
"""

from __future__ import annotations

import copy
import math
import numbers
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import _core
from .chain import ChainScenario, is_chain, one_link
from .errors import ScenarioError

#: Largest trajectory log accepted, in samples (13 float64 columns each): about 2 GiB.
MAX_LOG_SAMPLES = 20_000_000


@dataclass(frozen=True)
class Field:
    """One scenario key as the core's schema defines it (``flexjoint._core.schema``): its type,
    default (None: none, or the preset's or the plant's value, as ``doc`` says), allowed values
    (the text of the messages) and meaning."""

    kind: str  # "float", "int", "bool", "str", "signal", "vary"
    default: Any
    allowed: str = ""
    doc: str = ""
    choices: tuple = ()
    #: Whether the runs of an override batch may differ in it.
    overridable: bool = False


#: The schema of the core (crates/flexjoint-core/src/schema.rs): keys, terms, laws, presets.
_SCHEMA = _core.schema()


def _fields() -> dict[str, dict[str, Field]]:
    tables: dict[str, dict[str, Field]] = {}
    for key in _SCHEMA["keys"]:
        table, _, name = key["path"].rpartition(".")
        tables.setdefault(table, {})[name] = Field(key["kind"], key["default"], key["allowed"], key["doc"],
                                                   tuple(key["choices"]), key["overridable"])
    return tables


#: Every key, by table: what the core's schema says (the key reference of docs/scenarios.md).
SCHEMA: dict[str, dict[str, Field]] = _fields()
#: Plant presets. ``paper``: Table 2 of the paper (units as in erratum E7).
PRESETS: dict[str, dict[str, float]] = _SCHEMA["presets"]
_PLANT_KEYS = tuple(k for k in SCHEMA["model"])
#: Switching functions of the ISMC: the paper's sign, a boundary layer, super-twisting.
SWITCHING = SCHEMA["controller.ismc"]["switching"].choices
#: What flexjoint.Controller.step returns while a fault holds (control/guard.rs).
FAULT_POLICIES = SCHEMA["safety"]["policy"].choices
#: Keys of the idapbc table that belong to each law.
LAW_KEYS: dict[str, tuple[str, ...]] = {law: tuple(gains) for law, gains in _SCHEMA["law_keys"].items()}
#: The keys of a signal term, and their defaults (docs/scenarios.md, "Signals").
_TERM_KEYS = {t["name"]: t for t in _SCHEMA["terms"]}
TERM_KINDS = _TERM_KEYS["kind"]["choices"]
#: Keys that fix the time grid or the plant engine: shared by all runs of a batch.
GRID_KEYS = tuple(_SCHEMA["grid_keys"])
#: The signals, by path: their (table, key).
SIGNALS = {f"{t}.{k}": (t, k) for t, fields in SCHEMA.items() for k, f in fields.items() if f.kind == "signal"}
#: A number of a signal term: ``disturbance.tau_f[1].amplitude``; without an index, term 0.
TERM_PATH = re.compile(r"^(reference\.q_d|disturbance\.tau_f|disturbance\.tau_ext)(?:\[(\d+)\])?\.(\w+)$")


def _is_number(value: Any) -> bool:
    """A real number, Python's or numpy's (numpy.float32, numpy.int64, ...); never a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _plain(kind: str, value: Any) -> Any:
    """A checked value as a plain Python value: numpy scalars would not survive TOML."""
    if kind == "float":
        return float(value)
    if kind == "int":
        return int(value)
    return value


def _terms(value: Any, number_kind: str) -> list[dict]:
    """A checked signal as its complete term tables: a number is a step at 0 or a constant."""
    if _is_number(value):
        value = [{"kind": number_kind, "amplitude": value}]
    return [{name: term["kind"] if name == "kind" else float(term.get(name, key["default"]))
             for name, key in _TERM_KEYS.items()} for term in value]


#: Distributions of a Monte Carlo parameter: nominal x (1 + fraction U(-1, 1)), or nominal x
#: (1 + fraction N(0, 1)) with N truncated at 4 standard deviations (T-eq. 47).
DISTRIBUTIONS = ("uniform", "normal")
_VARY_TABLE = "{key = \"plant.K\", dist = \"uniform\", fraction = 0.2}"


def _vary_entry(where: str, entry: Any) -> dict:
    """One ``montecarlo.vary`` table (read by the Python front end only: the core runs the
    draws as batch overrides, which it checks itself)."""
    if not isinstance(entry, dict):
        raise ScenarioError(f"{where}: expected a table like {_VARY_TABLE}")
    unknown = sorted(set(entry) - {"key", "dist", "fraction"})
    if unknown:
        raise ScenarioError(f"{where}.{unknown[0]}: unknown key; allowed keys are key, dist, fraction")
    for name in ("key", "dist", "fraction"):
        if name not in entry:
            raise ScenarioError(f"{where}.{name}: missing")
    key, dist, fraction = entry["key"], entry["dist"], entry["fraction"]
    if not isinstance(key, str):
        raise ScenarioError(f"{where}.key: expected str, got {type(key).__name__} {key!r}")
    if not isinstance(dist, str):
        raise ScenarioError(f"{where}.dist: expected str, got {type(dist).__name__} {dist!r}")
    if dist not in DISTRIBUTIONS:
        raise ScenarioError(f"{where}.dist = {dist!r}: allowed values are {', '.join(DISTRIBUTIONS)}")
    if not _is_number(fraction):
        raise ScenarioError(f"{where}.fraction: expected float, got {type(fraction).__name__} {fraction!r}")
    if not (math.isfinite(fraction) and 0 <= fraction < 1):
        raise ScenarioError(f"{where}.fraction = {float(fraction)!r}: allowed values are finite numbers in [0, 1)")
    return {"key": key, "dist": dist, "fraction": float(fraction)}


def vary_tables(path: str, value: Any) -> list[dict]:
    if not isinstance(value, list):
        raise ScenarioError(f"{path}: expected a list of tables like {_VARY_TABLE}")
    out = [_vary_entry(f"{path}[{i}]", v) for i, v in enumerate(value)]
    keys = [v["key"] for v in out]
    duplicate = next((k for k in keys if keys.count(k) > 1), None)
    if duplicate:
        raise ScenarioError(f"{path}: {duplicate} appears twice")
    return out


def _split_tables(raw: dict) -> dict[str, dict]:
    """The nested tables of a checked scenario as {"controller.dob": {...}, ...}."""
    tables: dict[str, dict] = {name: {} for name in SCHEMA}

    def walk(prefix: str, node: dict):
        for key, value in node.items():
            path = f"{prefix}.{key}" if prefix else key
            if path in SCHEMA:
                walk(path, value)
            else:
                tables[prefix][key] = value

    walk("", raw)
    return tables


def _filled(table: str, given: dict) -> dict:
    """A checked table with every key at its value or its default."""
    out = {}
    for key, spec in SCHEMA[table].items():
        where = f"{table}.{key}" if table else key
        value = given.get(key, copy.deepcopy(spec.default))
        if spec.kind == "signal":
            out[key] = _terms(value, "step" if where == "reference.q_d" else "constant")
        elif spec.kind == "vary":
            out[key] = vary_tables(where, value)
        else:
            out[key] = None if value is None else _plain(spec.kind, value)
    return out


def number_kind(raw: dict, path: str, where: str) -> str:
    """The kind ("float" or "int") of a number of the scenario ``raw`` (nested tables) that the
    runs of a batch may change: a key (``plant.K``) or a signal term's number
    (``disturbance.tau_f[0].amplitude``); the core's schema says whether this scenario reads it.
    Errors start with ``where``."""
    try:
        return _core.number_kind(raw, path)
    except ValueError as e:
        raise ScenarioError(f"{where}: {e}") from None


def number_value(data: dict, path: str) -> float | None:
    """The value of a path :func:`number_kind` accepts, in the validated ``data``; None if unset
    (``actuator.tau_max`` without a limit). The model's keys give the effective model."""
    match = TERM_PATH.match(path)
    if match:
        table, name = SIGNALS[match.group(1)]
        return float(data[table][name][int(match.group(2) or 0)][match.group(3)])
    table, _, name = path.rpartition(".")
    value = effective_model(data)[name] if table == "model" else data[table][name]
    return None if value is None else float(value)


def _check_vary_keys(raw: dict, data: dict) -> None:
    """Every ``montecarlo.vary`` key must be a number of this scenario that a run can change."""
    for i, entry in enumerate(data["montecarlo"]["vary"]):
        key = entry["key"]
        where = f"montecarlo.vary[{i}].key = {key!r}"
        if number_kind(raw, key, where) == "int":
            raise ScenarioError(f"{where}: an integer key; allowed are real-valued keys "
                                "(a draw nominal x (1 + fraction x noise) is not an integer)")
        if number_value(data, key) is None:
            raise ScenarioError(f"{where}: not set in this scenario; give it a nominal value to vary it")


def effective_model(data: dict) -> dict:
    """The controller's nominal model: each ``model`` key the scenario sets, else the plant's value."""
    return {k: data["plant"][k] if data["model"][k] is None else data["model"][k] for k in _PLANT_KEYS}


def validate(raw: dict) -> dict:
    """Checks a raw scenario mapping and returns it complete, with every default filled in.

    The checks are the core's (``flexjoint._core.check_scenario``, the reader the C ABI uses
    too), but for ``montecarlo.vary``, which only this package reads. The ``model`` keys the
    scenario does not set stay None: the controller's model follows the plant there
    (:func:`effective_model`), also after the plant changes (``with_values``), and
    :meth:`Scenario.to_toml_dict` does not write them out.
    """
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario: expected a table, got {type(raw).__name__}")
    try:
        _core.check_scenario(raw)
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    out = {name: _filled(name, given) for name, given in _split_tables(raw).items()}
    plant = dict(PRESETS[out["plant"]["preset"]])
    plant.update({k: v for k, v in out["plant"].items() if k in _PLANT_KEYS and v is not None})
    out["plant"] = {"preset": out["plant"]["preset"], **plant}
    _check_vary_keys(raw, out)
    return out


def _set_term(raw: dict, key: str, match: re.Match, value: Any) -> None:
    """Sets a number of a signal term in the nested tables ``raw`` (``disturbance.tau_f[1].t0``)."""
    table, name = SIGNALS[match.group(1)]
    index, number = int(match.group(2) or 0), match.group(3)
    numbers = [n for n, t in _TERM_KEYS.items() if t["kind"] == "float"]
    if number not in numbers:
        raise ScenarioError(f"{key}: a signal term's numbers are {', '.join(numbers)}")
    terms = raw.setdefault(table, {}).get(name)
    terms = _terms(terms, "step" if match.group(1) == "reference.q_d" else "constant") if _is_number(terms) else terms
    if not isinstance(terms, list) or index >= len(terms):
        n = len(terms) if isinstance(terms, list) else 0
        raise ScenarioError(f"{key}: {match.group(1)} has {n} term(s); term {index} does not exist "
                            f"(allowed indices 0 ..= {n - 1})")
    terms[index] = {**terms[index], number: value}
    raw[table][name] = terms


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
        """A copy with some keys changed, validated again. A key is a dotted path
        (``plant.K``) or a number of a signal term (``disturbance.tau_f[0].amplitude``; without
        ``[i]``, term 0), the paths batch overrides take.

        Numbers may be numpy scalars; None unsets a key whose default is none. The controller's
        model follows a changed ``plant.*`` key unless this scenario sets the ``model.*`` key
        itself, as when the file says so.
        """
        raw = self.to_toml_dict()
        for key, value in values.items():
            match = TERM_PATH.match(key)
            if match:
                _set_term(raw, key, match, value)
                continue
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
        """What one run integrates, from the core's typed specification: ``plant`` (the physical
        plant, mismatch factors applied), ``model``, ``sensor`` (None when ideal), ``friction``
        (None when there is none), ``sim`` and ``tau_max``."""
        return _core.run_parts(self.to_toml_dict())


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


def load_scenario(path: str | Path) -> "Scenario | ChainScenario":
    """Reads and validates a scenario TOML file: a :class:`Scenario`, or a
    :class:`flexjoint.chain.ChainScenario` if the file has ``[[joints]]`` (a robot of n joints).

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
        if is_chain(raw):
            return ChainScenario.from_dict(raw, path)
        return Scenario(validate(raw), path)
    except ScenarioError as e:
        raise ScenarioError(f"{path}: {e}") from None


def as_scenario(scenario: "Scenario | ChainScenario | str | Path", chains: bool = False) -> "Scenario | ChainScenario":
    """A Scenario as it is, or the scenario file at a path; a ChainScenario (``[[joints]]``) only
    where ``chains`` says the caller takes one, else a ScenarioError that says so."""
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(scenario)
    if isinstance(scenario, ChainScenario):
        if not chains:
            one_link(scenario, "this")
        return scenario
    if isinstance(scenario, Scenario):
        return scenario
    raise TypeError(f"scenario: expected a Scenario or a path to a TOML file, got {type(scenario).__name__}")


def scenario_from_dict(raw: dict) -> Scenario:
    """Validates a scenario given as nested dicts (the TOML structure)."""
    return Scenario(validate(copy.deepcopy(raw)))


def schema_markdown() -> str:
    """The key reference of docs/scenarios.md, generated from :data:`SCHEMA` (the core's schema)."""
    lines = ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    for table, fields in SCHEMA.items():
        for key, spec in fields.items():
            default = "—" if spec.default is None else repr(spec.default)
            name = f"{table}.{key}" if table else key
            lines.append(f"| `{name}` | {spec.kind} | {default} | {spec.allowed or 'any'} | {spec.doc} |")
    return "\n".join(lines)
