"""The n-joint part of the reproduction (flexjoint.joints_report): both robots under the three
controllers, their figures, the metrics for metrics.json and the REPORT.md section."""

import math

import pytest

from flexjoint import joints_report


@pytest.fixture(scope="module")
def joints():
    return joints_report.run_joints()


def test_every_robot_runs_under_every_controller(joints):
    assert set(joints.runs) == {"two_link", "seven_joint"}
    for name, runs in joints.runs.items():
        assert list(runs) == list(joints_report.CONTROLLERS)
        for label, run in runs.items():
            assert not run.diverged, f"{name}, {label}: {run.message()}"
    # The baselines are the same scenario with one block off.
    seven = joints.runs["seven_joint"]
    assert all(v == 0.0 for v in seven["IDA-PBC"].metrics()["max_sigma"])
    assert all(v > 0.0 for v in seven["proposed"].metrics()["max_sigma"])


def test_the_proposed_controller_has_the_smallest_error_on_the_seven_joint_arm(joints):
    rms = {label: run.metrics()["rms_e"] for label, run in joints.runs["seven_joint"].items()}
    for joint in range(7):
        assert rms["proposed"][joint] < min(rms["IDA-PBC"][joint], rms["ISMC without DOB"][joint]), joint


def test_the_metrics_and_the_section_say_what_the_runs_say(joints, tmp_path):
    metrics = joints_report.metrics(joints)
    rms = metrics["two_link"]["proposed"]["rms_e"]
    assert len(rms) == 2 and all(math.isfinite(v) for v in rms)
    assert metrics["two_link"]["proposed"]["divergence"] is None
    text = "\n".join(joints_report.section(joints))
    cells = ", ".join(f"{v:.3g}" for v in rms)
    assert f"| proposed | {cells} |" in text
    paths = joints_report.figures(joints, tmp_path, tmp_path)
    assert sorted(p.name for p in paths) == ["joints_seven_joint.png", "joints_two_link.png"]
    assert all(p.stat().st_size > 10_000 for p in paths)
