"""Realism options of a scenario reach the run: sensor, friction, actuator limit, mismatch."""

import numpy as np
import pytest

import flexjoint as fj

from conftest import PAPER

BASE = fj.load_scenario(PAPER / "proposed_both.toml").with_values({"sim.Ts": 1e-3, "sim.T": 4.0})


def run(**values):
    return fj.simulate(BASE.with_values(values))


def test_all_options_are_off_by_default():
    core = BASE.to_core()
    assert core["sensor"] is None and core["friction"] is None and core["tau_max"] is None
    assert core["plant"] == core["model"]


def test_noise_is_seeded_and_changes_the_run():
    a, b = run(**{"sensor.noise_q": 1e-3, "sensor.seed": 1}), run(**{"sensor.noise_q": 1e-3, "sensor.seed": 1})
    c = run(**{"sensor.noise_q": 1e-3, "sensor.seed": 2})
    ideal = fj.simulate(BASE)
    assert np.array_equal(a["tau_m"], b["tau_m"]), "same seed, same run"
    assert not np.array_equal(a["tau_m"], c["tau_m"])
    assert not np.array_equal(a["tau_m"], ideal["tau_m"])
    # the controller sees noise on q, so th_d (through the DOB and the PD law) gets rougher with it
    louder = run(**{"sensor.noise_q": 1e-2, "sensor.seed": 1})
    assert ideal.metrics()["tv_th_d"] < a.metrics()["tv_th_d"] < louder.metrics()["tv_th_d"]


def test_quantisation_and_delay_reach_the_controller():
    ideal = fj.simulate(BASE)
    coarse = run(**{"sensor.counts_per_rev": 512})
    assert not np.array_equal(coarse["tau_m"], ideal["tau_m"])
    delayed = run(**{"sensor.delay": 2})
    assert np.array_equal(delayed["tau_m"][:1], ideal["tau_m"][:1])  # at t0 the line holds x(0)
    assert not np.array_equal(delayed["tau_m"], ideal["tau_m"])


def test_actuator_limit_holds_and_sigma_does_not_wind_up():
    limited = run(**{"actuator.tau_max": 300.0})
    assert not limited.diverged
    assert np.max(np.abs(limited["tau_m"])) <= 300.0
    assert np.mean(np.abs(limited["tau_m"]) == 300.0) > 0.1, "the limit is active a good share of the time"
    # the nominal model is fed what the actuator applied, so sigma stays within its band
    band = 2 * 1e-3 * 110 / 0.11**2
    assert limited.metrics()["max_sigma"] <= band


def test_friction_is_a_matched_disturbance_the_ismc_removes():
    friction = {"friction.viscous": 0.5, "friction.coulomb": 20.0}
    base = BASE.with_values({"disturbance.tau_f": 0.0, "disturbance.tau_ext": 0.0, "sim.Ts": 1e-4})
    with_ismc = fj.simulate(base.with_values(friction)).metrics()["rms_e"]
    without = fj.simulate(base.with_values({**friction, "controller.ismc.enabled": False})).metrics()["rms_e"]
    clean = fj.simulate(base).metrics()["rms_e"]
    assert without > 10 * with_ismc
    assert with_ismc < 2 * clean


def test_mismatch_factors_scale_the_physical_plant_only():
    s = BASE.with_values({"mismatch.K": 1.2, "mismatch.B": 0.8})
    core = s.to_core()
    assert core["plant"]["K"] == pytest.approx(120.0) and core["plant"]["B"] == pytest.approx(0.44)
    assert core["model"]["K"] == 100.0 and core["model"]["B"] == 0.55
    assert fj.simulate(s).metrics()["rms_e"] != fj.simulate(BASE).metrics()["rms_e"]
