"""Every JSON file the package writes is strict JSON: a value that does not exist is null, never NaN."""

import json
import math

import numpy as np
import pytest
import tomli_w

from flexjoint.cli import main
from flexjoint.strictjson import dumps, finite_or_none

from test_api import UNSTABLE


def strict_loads(text: str):
    """json.loads that refuses NaN, Infinity and -Infinity, as a strict parser does."""
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def test_non_finite_floats_become_null_at_any_depth():
    value = {"a": math.nan, "b": [1.0, math.inf, {"c": -math.inf, "d": (np.float32(2.5), np.float64("nan"))}],
             "e": np.array([1.0, np.nan]), "f": np.int64(3), "g": True, "h": "text", "i": None}
    assert finite_or_none(value) == {"a": None, "b": [1.0, None, {"c": None, "d": [2.5, None]}],
                                     "e": [1.0, None], "f": 3, "g": True, "h": "text", "i": None}
    assert strict_loads(dumps(value))["b"][2]["d"] == [2.5, None]


def test_dumps_refuses_what_it_cannot_write_strictly():
    with pytest.raises(TypeError):
        dumps({"x": object()})


def test_simulate_writes_null_for_metrics_of_a_run_that_diverged_before_its_window(tmp_path, write_toml, capsys):
    late_window = {**UNSTABLE, "sim": {**UNSTABLE["sim"], "metrics_from": 4.0}}  # diverges at t = 3.19 s
    assert main(["simulate", str(write_toml(tomli_w.dumps(late_window))), "--out", str(tmp_path)]) == 3  # exit status of a diverged run
    metrics = strict_loads((tmp_path / "metrics.json").read_text())
    assert metrics["rms_e"] is None and metrics["window"] == 0.0 and metrics["peak_tau_m"] > 0


def test_montecarlo_summary_is_strict_when_no_run_stays_bounded(tmp_path, write_toml, capsys):
    raw = {**UNSTABLE, "montecarlo": {"vary": [{"key": "plant.K", "dist": "uniform", "fraction": 0.01}], "worst": 2}}
    assert main(["montecarlo", str(write_toml(tomli_w.dumps(raw))), "--n", "3", "--out", str(tmp_path)]) == 0
    summary = strict_loads((tmp_path / "summary.json").read_text())
    assert summary["bounded"] == 0.0 and summary["rms_e"] == {"p5": None, "p50": None, "p95": None, "p99": None}
