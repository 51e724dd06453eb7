"""Chattering metrics against closed forms, and the trade-off the switching laws make."""

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.chattering import high_frequency_rms, markdown, tradeoff

from conftest import PAPER


def test_high_frequency_rms_of_sines():
    ts = 1e-4
    t = np.arange(100_000) * ts  # 10 s: whole periods of both sines
    slow, fast = 3.0 * np.sin(2 * np.pi * 2 * t), 0.5 * np.sin(2 * np.pi * 200 * t)
    assert high_frequency_rms(slow + fast, ts, 50.0) == pytest.approx(0.5 / np.sqrt(2), rel=1e-3)
    assert high_frequency_rms(slow, ts, 50.0) < 1e-6
    # a window of no whole number of periods: the slow sine must not leak above the cut-off
    assert high_frequency_rms((slow + fast)[:23_456], ts, 50.0) == pytest.approx(0.5 / np.sqrt(2), rel=1e-2)
    square = np.sign(np.sin(2 * np.pi * 1000 * t + 0.1))
    assert high_frequency_rms(square, ts, 50.0) == pytest.approx(1.0, rel=1e-2)


@pytest.fixture(scope="module")
def rows():
    base = fj.load_scenario(PAPER / "proposed_matched.toml").with_values({"sim.T": 4.0})
    return {(r["Ts"], r["switching"]): r for r in tradeoff(base)}


def test_sign_chatters_at_the_sample_rate_and_smooth_laws_do_not(rows):
    for ts in (1e-3, 1e-4):
        sign, sat, st = rows[(ts, "sign")], rows[(ts, "sat, phi = 1 band")], rows[(ts, "super-twisting")]
        assert sign["hf_rms_tau_m"] > 500 and sat["hf_rms_tau_m"] < 1 and st["hf_rms_tau_m"] < 1
        assert sign["tv_tau_m"] > 1000 * sat["tv_tau_m"]
        assert sign["max_sigma"] <= sign["band"]
    # total variation of sign switching scales with 1/Ts
    assert rows[(1e-4, "sign")]["tv_tau_m"] / rows[(1e-3, "sign")]["tv_tau_m"] == pytest.approx(10, rel=0.1)


def test_a_wider_boundary_layer_costs_tracking(rows):
    errors = [rows[(1e-3, f"sat, phi = {k} band")]["rms_e"] for k in (1, 5, 20)]
    assert errors[0] < errors[1] < errors[2]
    assert rows[(1e-3, "super-twisting")]["rms_e"] < rows[(1e-3, "sign")]["rms_e"]


def test_table_has_one_row_per_run(rows):
    assert markdown(list(rows.values())).count("\n") == len(rows) + 1
