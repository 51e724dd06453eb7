"""Tuning a robot (flexjoint.chain_tuning, docs/tuning.md "Robots with n joints"): each joint
searched by the one-link tuner, the robot certified whole. One joint's robot check is the
one-link tuner's check; one loop with the others closed is the state-space closure; the
certificate's numbers are the ones its scenario gives when checked and simulated again."""

import json
from dataclasses import replace

import control
import numpy as np
import pytest

import flexjoint
from flexjoint import chain_tuning, tuning
from flexjoint.chain import simulate_chain
from flexjoint.chain_analysis import frequency_response, joint_one_link, linearize_chain, loop_responses, one_loop
from flexjoint.chain_tables import start_inertia
from flexjoint.chain_tuning import (CHAIN_BOX_KEYS, at_chain_corner, chain_check, chain_corners, inertia_spans, joint_free,
                                    multiloop_disk_margin, ranked_sets, search_joints)
from flexjoint.cli import main
from flexjoint.errors import ScenarioError
from flexjoint.shipped import shipped_scenarios

from conftest import one_joint_chain

TWO_LINK = shipped_scenarios("n_joints") / "two_link.toml"
PAPER = shipped_scenarios("paper") / "proposed_both.toml"
SMALL = ["--free", "controller.link.kp", "--free", "controller.dob.cutoff", "--maxiter", "2", "--popsize", "3"]


@pytest.fixture(scope="module")
def two_link():
    return flexjoint.load_scenario(TWO_LINK)


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune")
    assert main(["tune", str(TWO_LINK), "--out", str(out), *SMALL, "--mc-runs", "8"]) == 0
    return out, json.loads((out / "certificate.json").read_text()), flexjoint.load_scenario(out / "two_link_tuned.toml")


def test_a_robots_tune_writes_each_joints_gains(tuned, two_link):
    out, cert, scenario = tuned
    assert (out / "bode.png").stat().st_size > 10_000
    assert sorted(cert["gains"]) == sorted(f"joints[{j}].{k}" for j in range(2)
                                           for k in ("controller.link.kp", "controller.dob.cutoff"))
    for key, value in cert["gains"].items():
        assert scenario.get(key) == pytest.approx(value, rel=1e-12)
    # Only the free gains moved: the robot and the other gains are the start's.
    for key in ("joints[1].K", "joints[0].mass", "controller.idapbc.Kd", "joints[0].controller.B0"):
        assert scenario.get(key) == two_link.get(key)
    assert [j["gains"] for j in cert["joints"]] == [
        {k.partition(".")[2]: v for k, v in cert["gains"].items() if k.startswith(f"joints[{j}].")} for j in range(2)]


def test_the_certificate_holds_what_it_states(tuned):
    _, cert, scenario = tuned
    c = cert["corners"]
    assert c["count"] == 16 and c["all_stable"] and c["max_spectral_radius"] <= cert["constraints"]["max_spectral_radius"]
    assert c["min_disk_margin_tau_m"] >= 0.5
    # The multiloop margin bounds every loop's own (the perturbations of the others are zero there).
    assert c["min_multiloop_disk_margin"] <= c["min_disk_margin_tau_m"] + 1e-9
    assert cert["nonlinear"]["bounded"] and cert["montecarlo"]["runs"] == 8
    # The certified set passed the held check, and says which set it is.
    assert cert["set"].startswith(("rank ", "path step ")) and "least worst RMS e" in cert["choice"]
    held, predicted = cert["nonlinear_held"], np.max([g["amplitudes"] for g in cert["grid"]], axis=0)
    assert held["bounded"] and np.all(np.asarray(held["worst_rms_e_per_joint"]) <= held["factor"] * predicted)
    # Checked again from the written scenario, one corner gives the certificate's numbers.
    factors = cert["grid"][5]["factors"]
    again = chain_check(at_chain_corner(scenario, factors), tuning.frequency_grid(scenario.ts, 120))
    assert again.radius == pytest.approx(cert["grid"][5]["spectral_radius"], rel=1e-12)
    np.testing.assert_allclose(again.disk_margins, cert["grid"][5]["disk_margins_tau_m"], rtol=1e-9)
    # The nonlinear corner (a batch row) is the single run of that corner.
    corner = cert["nonlinear"]["corners"][5]
    assert corner["factors"] == factors
    run = simulate_chain(at_chain_corner(scenario, factors), log=False)
    assert run.metrics()["rms_e"] == corner["rms_e"]


def test_a_corner_scales_the_robot_and_keeps_the_controllers_model(two_link):
    corners = chain_corners(0.2)
    assert len(corners) == 2 ** len(CHAIN_BOX_KEYS) and {v for c in corners for v in c.values()} == {0.8, 1.2}
    corner = at_chain_corner(two_link, {"mass": 1.2, "K": 0.8, "D": 1.2, "B": 0.8})
    for j in range(2):
        assert corner.get(f"joints[{j}].K") == pytest.approx(0.8 * two_link.get(f"joints[{j}].K"), rel=1e-15)
        assert corner.get(f"joints[{j}].mass") == pytest.approx(1.2 * two_link.get(f"joints[{j}].mass"), rel=1e-15)
    nominal = flexjoint.Controller(two_link)
    scaled = flexjoint.Controller(corner)
    state = dict(t=0.1, q=[0.3, 0.1], dq=[0.0, 0.2], th=[0.31, 0.1], dth=[0.0, 0.0])
    np.testing.assert_array_equal(scaled.step(**state), nominal.step(**state))


def test_one_joints_robot_check_is_the_one_link_check():
    one_link = flexjoint.load_scenario(PAPER)
    grid = tuning.frequency_grid(one_link.get("sim.Ts"), 120)
    single = tuning.linear_check(one_link, tuning.DESIGN_SENSOR, grid)
    robot = chain_check(one_joint_chain(one_link), grid)
    assert robot.radius == pytest.approx(single.radius, rel=1e-9)
    assert robot.disk_margins[0] == pytest.approx(single.disk_margins["tau_m"], rel=1e-6)
    assert robot.multiloop_disk_margin == pytest.approx(robot.disk_margins[0], rel=1e-12)


def test_one_loop_is_the_state_space_with_the_others_closed(two_link):
    loop = linearize_chain(two_link, discrete=True, open_at_tau_m=True)
    a, b, c = (np.asarray(m) for m in (loop.A, loop.B, loop.C))
    grid = np.array([0.3, 5.0, 80.0, 900.0])
    responses = loop_responses(loop, grid)
    for j, other in ((0, 1), (1, 0)):
        closed = control.ss(a - b[:, [other]] @ c[[other], :], b[:, [j]], c[[j], :], 0, loop.dt)
        expected = [frequency_response(closed, w)[0, 0] for w in grid]
        np.testing.assert_allclose(one_loop(responses, j), expected, rtol=1e-9)


def test_the_multiloop_margin_of_decoupled_loops_is_the_smallest_loops():
    rng = np.random.default_rng(3)
    loops = rng.normal(size=(50, 3)) + 1j * rng.normal(size=(50, 3))
    responses = np.array([np.diag(l) for l in loops])
    singles = [tuning.disk_margin(loops[:, j]) for j in range(3)]
    assert multiloop_disk_margin(responses) == pytest.approx(min(singles), rel=1e-12)


def test_the_dobs_order_is_refused_by_name(two_link):
    settings = tuning.Settings(free=("controller.dob.order",))
    with pytest.raises(ScenarioError, match=r"controller\.dob\.order cannot be tuned for a robot.*share one composition"):
        search_joints(two_link, settings, lambda text: None)
    default = joint_free(joint_one_link(two_link, 0), tuning.Settings())
    assert "controller.dob.order" not in default and "controller.dob.cutoff" in default


def test_ctrl_c_keeps_the_searched_joints_and_the_rest_start(two_link):
    lines = []

    def say(text):
        lines.append(text)
        if text.startswith("joint 0: generation 4"):
            raise KeyboardInterrupt

    search = search_joints(two_link, tuning.Settings(maxiter=20, popsize=3), say)
    assert search.interrupted and search.joints[0].generations == 4
    assert not any(line.startswith("joint 1") for line in lines)
    joint = joint_one_link(two_link, 1)
    start = {k: joint.get(k) for k in search.joints[1].problem.free}
    assert [c.values for c in search.joints[1].candidates] == [start]
    # The robot is then verified with the searched joint's candidates and the other's start.
    sets = ranked_sets(search)
    assert sets and all(s[1].values == start for s in sets) and all(s[0].feasible for s in sets)


def test_a_joint_without_a_feasible_candidate_fails_by_name(capsys):
    args = ["tune", str(TWO_LINK), "--free", "controller.link.kp", "--maxiter", "1", "--popsize", "2",
            "--disk-margin", "1.99", "--mc-runs", "0"]
    assert main(args) == 1
    assert "joints[0]: no candidate met the one-link constraints" in capsys.readouterr().err


def _two_sets(two_link) -> chain_tuning.ChainSearch:
    """Two sets of candidates that pass the robot's checks: the starting link kp, and 0.9 x it."""
    settings = tuning.Settings(free=("controller.link.kp",))
    starts = [chain_tuning._unsearched(joint_one_link(two_link, j), settings, {}) for j in range(2)]

    def softer(s):
        values = {k: 0.9 * v for k, v in s.candidates[0].values.items()}
        return tuning.Candidate(values, *s.problem.judge(values)[:3])

    return chain_tuning.ChainSearch([replace(s, candidates=[s.candidates[0], softer(s)], path=[])
                                     for s in starts], settings)


def test_a_set_without_a_rest_point_is_skipped_not_fatal(two_link, monkeypatch):
    search = _two_sets(two_link)
    real, calls, lines = chain_tuning.corner_checks, [], []

    def first_fails(*args):
        calls.append(args)
        if len(calls) == 1:
            raise ScenarioError("two_link: no rest point of the closed loop found near q_d")
        return real(*args)

    monkeypatch.setattr(chain_tuning, "corner_checks", first_fails)
    choice = chain_tuning.choose(two_link, search, lines.append)
    assert "no rest point" in lines[0] and len(calls) == 2
    assert choice is not None and choice.label == "rank 2" and choice.candidates == ranked_sets(search)[1]


def test_the_choice_is_the_passing_set_the_robot_tracks_best(two_link):
    search = _two_sets(two_link)
    sets = chain_tuning.candidate_sets(search)
    assert [label for label, _ in sets] == ["rank 1", "rank 2"]  # the paths' sets are the ranks' (deduplicated)
    grid = tuning.frequency_grid(two_link.ts, search.settings.frequencies)
    steady = chain_tuning.steady_references(two_link)
    judged = [chain_tuning.judge_set(two_link, label, c, search.settings, grid, steady) for label, c in sets]
    assert all(j.passed for j in judged) and judged[0].score != judged[1].score
    choice = chain_tuning.choose(two_link, search, lambda text: None)
    assert choice.label == min(judged, key=lambda j: j.score).label
    # Held and moving runs differ only in the reference: held, the RMS e is within the prediction's factor.
    predicted = np.max([c.amplitudes for _, c in choice.corners], axis=0)
    assert np.all(np.asarray(choice.held["worst_rms_e"]) <= tuning.NONLINEAR_FACTOR * predicted)


def test_ctrl_c_during_the_robots_checks_chooses_among_the_sets_passed(two_link, monkeypatch):
    search = _two_sets(two_link)
    real, lines = chain_tuning.judge_set, []

    def second_interrupted(chain, label, *args):
        if label == "rank 2":
            raise KeyboardInterrupt
        return real(chain, label, *args)

    monkeypatch.setattr(chain_tuning, "judge_set", second_interrupted)
    choice = chain_tuning.choose(two_link, search, lines.append)
    assert choice.label == "rank 1" and choice.passed
    assert lines[-1] == "interrupted: choosing among the 1 sets that passed so far"
    assert search.interrupted  # the certificate says so, and flexjoint tune exits 130


def test_a_required_multiloop_margin_rejects_the_sets_below_it(two_link):
    search = _two_sets(two_link)
    grid = tuning.frequency_grid(two_link.ts, search.settings.frequencies)
    sets = chain_tuning.candidate_sets(search)
    steady = chain_tuning.steady_references(two_link)
    least = [min(c.multiloop_disk_margin for _, c in chain_tuning.judge_set(two_link, *s, search.settings, grid, steady).corners)
             for s in sets]
    strict = replace(search, settings=replace(search.settings, multiloop_disk_margin=max(least) + 0.01))
    lines = []
    assert chain_tuning.choose(two_link, strict, lines.append) is None
    assert [f"least multiloop disk margin {m:.3g})" in line for m, line in zip(least, lines)] == [True, True]
    loose = replace(search, settings=replace(search.settings, multiloop_disk_margin=min(least) - 0.01))
    assert all(chain_tuning.judge_set(two_link, *s, loose.settings, grid, steady).passed for s in sets)


def test_the_multiloop_margin_is_refused_for_one_link(tmp_path, capsys):
    args = ["tune", str(PAPER), "--out", str(tmp_path / "out"), "--multiloop-disk-margin", "0.3", "--maxiter", "1"]
    assert main(args) == 2
    assert "multiloop_disk_margin = 0.3 applies to robots" in capsys.readouterr().err


def test_the_held_reference_is_the_rest_point_the_linear_check_describes(two_link):
    held = two_link.with_values(chain_tuning.steady_references(two_link))
    run = simulate_chain(held, log=True)
    for j in range(2):
        steady = held.get(f"joints[{j}].reference.q_d")
        assert isinstance(steady, float) and np.all(run[f"q_d[{j}]"] == steady)
    grid = tuning.frequency_grid(two_link.ts, 60)
    a, b = chain_check(two_link, grid), chain_check(held, grid)
    assert a.radius == b.radius and np.array_equal(a.amplitudes, b.amplitudes)


def test_the_search_paths_run_from_the_first_feasible_design_to_the_best(two_link):
    settings = tuning.Settings(free=("controller.link.kp", "controller.dob.cutoff"), maxiter=3, popsize=3)
    search = search_joints(two_link, settings, lambda text: None)
    for s in search.joints:
        assert s.path and all(c.feasible for c in s.path)
        assert s.path[-1].values == s.candidates[0].values
        assert all(a.score >= b.score for a, b in zip(s.path, s.path[1:]))
    steps = chain_tuning.path_sets(search)
    assert len(steps) == max(len(s.path) for s in search.joints)
    assert [c.values for c in steps[-1]] == [s.candidates[0].values for s in search.joints]


def test_each_joints_inertia_box_reaches_down_to_the_other_joints_free(two_link):
    m = np.asarray(start_inertia(two_link.raw))
    spans = inertia_spans(two_link, 0.2)
    for i, (low, high) in enumerate(spans):
        o = [k for k in range(2) if k != i]
        schur = m[i, i] - m[i, o] @ np.linalg.solve(m[np.ix_(o, o)], m[o, i])  # T-eq. 79
        assert low == pytest.approx(0.8 * schur / m[i, i], rel=1e-12) and high == 1.2
        assert schur < m[i, i]
    # The search judges the joint at the span's ends.
    search = search_joints(two_link, tuning.Settings(free=("controller.link.kp",), maxiter=1, popsize=1), lambda t: None)
    assert {c["M"] for c in search.joints[0].problem.corners} == set(spans[0])
    # One joint has no other joint to leave free: its box is the one-link box.
    assert inertia_spans(one_joint_chain(flexjoint.load_scenario(PAPER)), 0.2) == [(0.8, 1.2)]
