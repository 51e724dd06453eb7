"""Rigid-body dynamics of a serial chain of revolute joints (``_core.chain_dynamics``: RNEA, CRBA,
ABA) against Pinocchio, and against closed forms that need neither.

The robot is the dict ``chain_dynamics`` takes: ``{"gravity": [gx, gy, gz], "joints": [...]}``,
base to tip, each joint with ``origin_xyz``, ``origin_rpy`` (URDF ``<origin>``,
R = Rz(yaw) Ry(pitch) Rx(roll)), ``axis`` (in the joint's frame), ``mass``, ``com`` and
``inertia = [ixx, iyy, izz, ixy, ixz, iyz]`` about the centre of mass, in the frame after the
joint's rotation (URDF ``<inertial>`` with ``<origin xyz=com rpy="0 0 0"/>``).

Pinocchio is reached two independent ways (a model built joint by joint, and the same robot
written as URDF text and parsed); the two must agree before either is trusted as the reference.
Every quantity must match to a relative error ``max|ours - pin| / max|pin|`` of at most 1e-10.

``python tests/test_chain_dynamics.py [n] [seed]`` prints ours and Pinocchio's side by side for
one random chain of n joints.
"""

from __future__ import annotations

import math
import sys
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from flexjoint import _core

try:
    import pinocchio as pin
except ImportError:  # the closed-form and error tests below run without it
    pin = None

needs_pin = pytest.mark.skipif(pin is None, reason="pinocchio (pip package 'pin', the test extra) not installed")

ROOT = Path(__file__).resolve().parents[1]
N_JOINTS = ROOT / "scenarios" / "n_joints"

RTOL = 1e-10
QUANTITIES = ("M", "nle", "g", "rnea", "aba")
G0 = 9.81


# --------------------------------------------------------------------------------------------
# Conventions, written out once


def rpy_matrix(rpy) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def axis_rotation(axis, angle: float) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` about the unit vector ``axis``."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def inertia_matrix(six) -> np.ndarray:
    """[ixx, iyy, izz, ixy, ixz, iyz] -> the symmetric 3x3 tensor (URDF's elements, not negated)."""
    ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in six)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def rel_err(ours, ref, scale: float = 1e-300) -> float:
    """max |ours - ref| / max(max |ref|, scale): `scale` is the quantity's natural size, for
    values that vanish (g at q = pi/2 is rounding noise of m g0 l, not a value to be matched
    digit by digit)."""
    ours, ref = np.asarray(ours, dtype=float), np.asarray(ref, dtype=float)
    assert ours.shape == ref.shape, f"shape {ours.shape}, expected {ref.shape}"
    return float(np.max(np.abs(ours - ref)) / max(float(np.max(np.abs(ref))), scale))


# --------------------------------------------------------------------------------------------
# Pinocchio, two ways


def _unit(axis) -> np.ndarray:
    a = np.asarray(axis, dtype=float)
    return a / np.linalg.norm(a)


_ALIGNED = {(1.0, 0.0, 0.0): "RX", (0.0, 1.0, 0.0): "RY", (0.0, 0.0, 1.0): "RZ"}


def pin_model(robot: dict, aligned_types: bool = False):
    """A ``pin.Model`` built joint by joint.

    Each joint is placed at ``SE3(Rz Ry Rx, origin_xyz)`` in its parent's frame and rotates about
    its axis (``JointModelRevoluteUnaligned``; with ``aligned_types`` a +x, +y or +z axis gets
    ``JointModelRX``/``RY``/``RZ`` instead -- a -z axis must stay unaligned, RZ would flip q's
    sign); the link's inertia is attached at the joint frame itself, the centre of mass as the
    lever and the 3x3 tensor about it. Gravity is the linear part of ``model.gravity``.
    """
    model = pin.Model()
    parent = 0
    for i, j in enumerate(robot["joints"]):
        axis = _unit(j["axis"])
        kind = _ALIGNED.get(tuple(axis.tolist())) if aligned_types else None
        joint = getattr(pin, f"JointModel{kind}")() if kind else pin.JointModelRevoluteUnaligned(axis)
        placement = pin.SE3(rpy_matrix(j["origin_rpy"]), np.asarray(j["origin_xyz"], dtype=float))
        jid = model.addJoint(parent, joint, placement, f"joint{i}")
        inertia = pin.Inertia(float(j["mass"]), np.asarray(j["com"], dtype=float), inertia_matrix(j["inertia"]))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    model.gravity = pin.Motion(np.r_[np.asarray(robot["gravity"], dtype=float), 0.0, 0.0, 0.0])
    return model


def _f(x) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.atleast_1d(x))


def urdf_text(robot: dict) -> str:
    """The same robot as URDF: link_i is the frame after joint i; ``revolute`` (not
    ``continuous``, which Pinocchio models with nq = 2, cos and sin) with wide limits."""
    lines = ['<?xml version="1.0"?>', '<robot name="chain">', '  <link name="base"/>']
    for i, j in enumerate(robot["joints"]):
        ixx, iyy, izz, ixy, ixz, iyz = (float(v) for v in j["inertia"])
        parent = "base" if i == 0 else f"link{i - 1}"
        lines += [
            f'  <link name="link{i}">',
            "    <inertial>",
            f'      <origin xyz="{_f(j["com"])}" rpy="0 0 0"/>',
            f'      <mass value="{_f(j["mass"])}"/>',
            f'      <inertia ixx="{_f(ixx)}" ixy="{_f(ixy)}" ixz="{_f(ixz)}" iyy="{_f(iyy)}" iyz="{_f(iyz)}" izz="{_f(izz)}"/>',
            "    </inertial>",
            "  </link>",
            f'  <joint name="joint{i}" type="revolute">',
            f'    <parent link="{parent}"/>',
            f'    <child link="link{i}"/>',
            f'    <origin xyz="{_f(j["origin_xyz"])}" rpy="{_f(j["origin_rpy"])}"/>',
            f'    <axis xyz="{_f(_unit(j["axis"]))}"/>',
            '    <limit lower="-1e6" upper="1e6" effort="1e6" velocity="1e6"/>',
            "  </joint>",
        ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def pin_model_from_urdf(robot: dict):
    model = pin.buildModelFromXML(urdf_text(robot))
    model.gravity = pin.Motion(np.r_[np.asarray(robot["gravity"], dtype=float), 0.0, 0.0, 0.0])
    return model


def pin_dynamics(model, q, dq, ddq, tau) -> dict[str, np.ndarray]:
    """The five quantities of ``chain_dynamics`` from Pinocchio. The library's ``crba`` fills
    only the upper triangle of ``data.M`` (the Python binding of pin 4.1 returns it mirrored,
    not every version does): the upper triangle is taken and mirrored either way."""
    data = model.createData()
    q, dq, ddq, tau = (np.asarray(v, dtype=float) for v in (q, dq, ddq, tau))
    m = np.array(pin.crba(model, data, q), copy=True)
    m = np.triu(m) + np.triu(m, 1).T
    return {
        "M": m,
        "nle": np.array(pin.nonLinearEffects(model, data, q, dq), copy=True),
        "g": np.array(pin.computeGeneralizedGravity(model, data, q), copy=True),
        "rnea": np.array(pin.rnea(model, data, q, dq, ddq), copy=True),
        "aba": np.array(pin.aba(model, data, q, dq, tau), copy=True),
    }


def ours(robot: dict, q, dq, ddq, tau) -> dict[str, np.ndarray]:
    return _core.chain_dynamics(robot, list(map(float, q)), list(map(float, dq)), list(map(float, ddq)), list(map(float, tau)))


def assert_close(got: dict, ref: dict, what: str, rtol: float = RTOL, scale: float = 1e-300) -> None:
    errors = {k: rel_err(got[k], ref[k], scale) for k in QUANTITIES}
    bad = {k: e for k, e in errors.items() if not e <= rtol}
    assert not bad, f"{what}: relative errors above {rtol:g}: {bad} (all: {errors})"


# --------------------------------------------------------------------------------------------
# Random robots and states


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    qm, r = np.linalg.qr(rng.standard_normal((3, 3)))
    qm = qm * np.sign(np.diag(r))
    if np.linalg.det(qm) < 0:
        qm[:, 0] = -qm[:, 0]
    return qm


def random_axis(rng: np.random.Generator) -> list[float]:
    """Half the time a signed coordinate axis, otherwise a random direction."""
    if rng.random() < 0.5:
        a = np.zeros(3)
        a[rng.integers(3)] = rng.choice([-1.0, 1.0])
        return a.tolist()
    return _unit(rng.standard_normal(3)).tolist()


def random_inertia(rng: np.random.Generator, mass: float) -> list[float]:
    """A rotated diagonal tensor whose principal moments come from positive second moments
    (I1 = s2 + s3, ...), so they are positive and satisfy the triangle inequality."""
    s = mass * rng.uniform(0.001, 0.05, 3)  # radii of gyration ~3-22 cm
    principal = np.diag([s[1] + s[2], s[0] + s[2], s[0] + s[1]])
    rot = random_rotation(rng)
    i = rot @ principal @ rot.T
    i = 0.5 * (i + i.T)
    return [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]


def random_robot(rng: np.random.Generator, n: int) -> dict:
    joints = []
    for _ in range(n):
        mass = float(rng.uniform(0.1, 10.0))
        joints.append(
            {
                "origin_xyz": rng.uniform(-0.5, 0.5, 3).tolist(),
                "origin_rpy": [float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(-np.pi / 2, np.pi / 2)), float(rng.uniform(-np.pi, np.pi))],
                "axis": random_axis(rng),
                "mass": mass,
                "com": rng.uniform(-0.3, 0.3, 3).tolist(),
                "inertia": random_inertia(rng, mass),
            }
        )
    gravity = [0.0, 0.0, -G0] if rng.random() < 0.5 else (G0 * _unit(rng.standard_normal(3))).tolist()
    return {"gravity": gravity, "joints": joints}


def random_state(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    return (rng.uniform(-np.pi, np.pi, n), rng.uniform(-3.0, 3.0, n), rng.uniform(-5.0, 5.0, n), rng.uniform(-20.0, 20.0, n))


SEEDS = range(8)  # chains per n
STATES = 3  # states per chain


def cases(n: int, seed: int):
    rng = np.random.default_rng([20260611, n, seed])
    robot = random_robot(rng, n)
    return robot, [random_state(rng, n) for _ in range(STATES)]


CHAINS = [pytest.param(n, s, id=f"n{n}-s{s}") for n in range(1, 8) for s in SEEDS]


# --------------------------------------------------------------------------------------------
# The oracle checked first: the two builders, the conventions, and its own bar


@needs_pin
def test_rpy_matrix_is_pinocchios_rpy():
    rng = np.random.default_rng(1)
    for _ in range(20):
        rpy = rng.uniform(-3, 3, 3)
        np.testing.assert_allclose(rpy_matrix(rpy), pin.rpy.rpyToMatrix(*rpy), rtol=0, atol=1e-15)
    # the order shows: a yaw of pi/2 after a roll of pi/2 sends z to +x, the other order would not
    np.testing.assert_allclose(rpy_matrix([np.pi / 2, 0, np.pi / 2]) @ [0, 0, 1], [1, 0, 0], atol=1e-15)


@needs_pin
@pytest.mark.parametrize("n", [3, 7])
def test_builders_agree(n):
    """Built joint by joint (unaligned joints; and coordinate-axis joint types) and parsed from
    URDF: the same dynamics, so a convention error in one builder shows."""
    rng = np.random.default_rng([7, n])
    robot = random_robot(rng, n)
    robot["joints"][0]["axis"] = [0.0, 0.0, 1.0]  # some joints on +x/+y/+z whatever the draw,
    robot["joints"][-1]["axis"] = [0.0, 1.0, 0.0]  # so the URDF parser picks RY/RZ for them
    robot["joints"][1]["axis"] = [0.0, 0.0, -1.0]
    direct = pin_model(robot)
    aligned = pin_model(robot, aligned_types=True)
    parsed = pin_model_from_urdf(robot)
    assert direct.nq == direct.nv == parsed.nq == parsed.nv == n
    kinds = [parsed.joints[i].shortname() for i in range(1, n + 1)]
    assert kinds[0] == "JointModelRZ" and kinds[-1] == "JointModelRY", kinds
    for _ in range(5):
        state = random_state(rng, n)
        ref = pin_dynamics(direct, *state)
        assert_close(pin_dynamics(parsed, *state), ref, "URDF vs addJoint", rtol=1e-12)
        assert_close(pin_dynamics(aligned, *state), ref, "RX/RY/RZ vs unaligned", rtol=1e-12)


@needs_pin
@pytest.mark.parametrize(("n", "seed"), CHAINS)
def test_pinocchio_meets_its_own_bar(n, seed):
    """The reference is consistent to well inside RTOL on every random chain: M symmetric
    positive definite, rnea = M ddq + nle, aba = M^-1 (tau - nle), so a failure of ours against
    it is ours."""
    robot, states = cases(n, seed)
    model = pin_model(robot)
    for q, dq, ddq, tau in states:
        p = pin_dynamics(model, q, dq, ddq, tau)
        assert np.all(np.linalg.eigvalsh(p["M"]) > 0)
        assert rel_err(p["M"] @ ddq + p["nle"], p["rnea"]) <= 1e-12
        assert rel_err(np.linalg.solve(p["M"], tau - p["nle"]), p["aba"]) <= RTOL / 10


# --------------------------------------------------------------------------------------------
# Closed forms, independent of Pinocchio


def single_link(joint: dict, gravity, q: float) -> tuple[float, float]:
    """M and g(q) of one link, worked out directly: the axis a and the centre of mass c in the
    joint frame (c rotated by q about a); M = a^T I a + m |a x c|^2 and g = dV/dq with
    V = -m gravity . (p + R0 c), i.e. g = -m gravity . R0 (a x c)."""
    a = _unit(joint["axis"])
    c = axis_rotation(a, q) @ np.asarray(joint["com"], dtype=float)
    r0 = rpy_matrix(joint["origin_rpy"])
    m = float(joint["mass"])
    inertia = axis_rotation(a, q) @ inertia_matrix(joint["inertia"]) @ axis_rotation(a, q).T
    mm = float(a @ inertia @ a + m * np.dot(np.cross(a, c), np.cross(a, c)))
    g = float(-m * np.dot(np.asarray(gravity, dtype=float), r0 @ np.cross(a, c)))
    return mm, g


MASS, LENGTH = 2.5, 0.4
# distinct elements, so [ixx, iyy, izz, ixy, ixz, iyz] read in URDF's order (ixx ixy ixz iyy iyz
# izz) would take izz = 0.0125 instead of 0.11 and show
PENDULUM_INERTIA = [0.07, 0.09, 0.11, 0.013, 0.0125, 0.017]


def pendulum() -> dict:
    """About z, gravity along -y, centre of mass at (l, 0, 0): at q = 0 the link is horizontal.
    Height y = l sin q, V = m g0 l sin q, so g(q) = dV/dq = m g0 l cos q (the torque that holds
    it, positive at q = 0), and M = izz + m l^2; one joint about a fixed axis has C = 0."""
    return {
        "gravity": [0.0, -G0, 0.0],
        "joints": [
            {
                "origin_xyz": [0.1, -0.2, 0.3],
                "origin_rpy": [0.0, 0.0, 0.0],
                "axis": [0.0, 0.0, 1.0],
                "mass": MASS,
                "com": [LENGTH, 0.0, 0.0],
                "inertia": PENDULUM_INERTIA,
            }
        ],
    }


PENDULUM_Q = [0.0, 0.3, -1.2, np.pi / 2, 2.5]


def pendulum_expected(q: float, dq: float, ddq: float, tau: float) -> dict[str, np.ndarray]:
    m = PENDULUM_INERTIA[2] + MASS * LENGTH**2
    g = MASS * G0 * LENGTH * math.cos(q)
    return {"M": np.array([[m]]), "nle": np.array([g]), "g": np.array([g]), "rnea": np.array([m * ddq + g]), "aba": np.array([(tau - g) / m])}


# single links with rotated origins, for the rpy order (gravity seen through Rz Ry Rx)
TILTED = [
    {
        "origin_xyz": [0.0, 0.0, 0.5], "origin_rpy": [0.7, -0.4, 1.1], "axis": [1.0, 0.0, 0.0],
        "mass": 1.5, "com": [0.05, 0.2, -0.1], "inertia": [0.02, 0.03, 0.04, 0.001, -0.002, 0.003],
    },
    {
        "origin_xyz": [0.2, 0.1, 0.0], "origin_rpy": [np.pi / 2, 0.3, np.pi / 2], "axis": _unit([1.0, -2.0, 0.5]).tolist(),
        "mass": 3.0, "com": [0.25, -0.1, 0.15], "inertia": [0.05, 0.06, 0.07, -0.004, 0.002, 0.001],
    },
]


SINGLE_LINKS = [pytest.param(joint, q, id=f"tilted{k}-q{q:.2f}") for k, joint in enumerate(TILTED) for q in PENDULUM_Q]


@needs_pin
@pytest.mark.parametrize("q", PENDULUM_Q)
def test_pendulum_closed_form_pinocchio(q):
    """The closed form and the oracle agree, so the closed form's conventions are the oracle's."""
    dq, ddq, tau = 1.3, -0.7, 4.0
    expected = pendulum_expected(q, dq, ddq, tau)
    for build in (pin_model, pin_model_from_urdf):
        assert_close(pin_dynamics(build(pendulum()), [q], [dq], [ddq], [tau]), expected, f"pendulum, {build.__name__}", rtol=1e-13)


@needs_pin
@pytest.mark.parametrize(("joint", "q"), SINGLE_LINKS)
def test_single_link_closed_form_pinocchio(joint, q):
    gravity = [1.0, -3.0, -9.2]
    mm, g = single_link(joint, gravity, q)
    p = pin_dynamics(pin_model({"gravity": gravity, "joints": [joint]}), [q], [0.0], [0.0], [0.0])
    assert rel_err(p["M"], [[mm]]) <= 1e-13 and rel_err(p["g"], [g]) <= 1e-13, (p["M"], mm, p["g"], g)


@pytest.mark.parametrize("q", PENDULUM_Q)
def test_pendulum_closed_form(q):
    dq, ddq, tau = 1.3, -0.7, 4.0
    expected = pendulum_expected(q, dq, ddq, tau)
    assert_close(ours(pendulum(), [q], [dq], [ddq], [tau]), expected, "pendulum", rtol=1e-12, scale=MASS * G0 * LENGTH)


@pytest.mark.parametrize(("joint", "q"), SINGLE_LINKS)
def test_single_link_closed_form(joint, q):
    gravity = [1.0, -3.0, -9.2]
    mm, g = single_link(joint, gravity, q)
    got = ours({"gravity": gravity, "joints": [joint]}, [q], [0.0], [0.0], [0.0])
    assert rel_err(got["M"], [[mm]]) <= 1e-12 and rel_err(got["g"], [g]) <= 1e-12, (got["M"], mm, got["g"], g)


@pytest.mark.parametrize(("n", "seed"), CHAINS)
def test_own_consistency(n, seed):
    """Without Pinocchio: M symmetric positive definite, nle = g at rest, rnea = M ddq + nle, and
    ABA inverts RNEA: rnea(q, dq, aba(q, dq, tau)) = tau."""
    robot, states = cases(n, seed)
    for q, dq, ddq, tau in states:
        d = ours(robot, q, dq, ddq, tau)
        assert set(QUANTITIES) <= set(d), sorted(d)
        m = d["M"]
        assert m.shape == (n, n) and d["nle"].shape == d["g"].shape == d["rnea"].shape == d["aba"].shape == (n,)
        assert float(np.max(np.abs(m - m.T))) <= 1e-14 * float(np.max(np.abs(m))), m
        assert np.all(np.linalg.eigvalsh(m) > 0), np.linalg.eigvalsh(m)
        assert rel_err(m @ ddq + d["nle"], d["rnea"]) <= RTOL
        back = ours(robot, q, dq, d["aba"], tau)["rnea"]
        assert rel_err(back, tau) <= RTOL, (back, tau)
        rest = ours(robot, q, np.zeros(n), np.zeros(n), tau)
        assert rel_err(rest["nle"], rest["g"]) <= RTOL and rel_err(rest["g"], d["g"]) <= RTOL


# --------------------------------------------------------------------------------------------
# Against Pinocchio


@needs_pin
@pytest.mark.parametrize(("n", "seed"), CHAINS)
def test_random_chains_against_pinocchio(n, seed):
    robot, states = cases(n, seed)
    model = pin_model(robot)
    for k, (q, dq, ddq, tau) in enumerate(states):
        assert_close(ours(robot, q, dq, ddq, tau), pin_dynamics(model, q, dq, ddq, tau), f"n = {n}, seed {seed}, state {k}")


def _find_robot(doc: Any) -> dict | None:
    """The first table (depth first) with a list of joint tables under ``joints``."""
    if isinstance(doc, dict):
        joints = doc.get("joints")
        if isinstance(joints, list) and joints and all(isinstance(j, dict) and "mass" in j for j in joints):
            return doc
        for v in doc.values():
            found = _find_robot(v)
            if found is not None:
                return found
    return None


def _find_gravity(doc: Any):
    if isinstance(doc, dict):
        g = doc.get("gravity")
        if isinstance(g, list) and len(g) == 3:
            return g
        for v in doc.values():
            found = _find_gravity(v)
            if found is not None:
                return found
    return None


def robot_from_scenario(path: Path) -> dict:
    doc = tomllib.loads(path.read_text())
    table = _find_robot(doc)
    assert table is not None, f"{path}: no table with a list of joints (each with a mass)"
    gravity = table.get("gravity", _find_gravity(doc))
    assert gravity is not None, f"{path}: no gravity = [gx, gy, gz]"
    keys = ("origin_xyz", "origin_rpy", "axis", "mass", "com", "inertia")
    for i, j in enumerate(table["joints"]):
        missing = [k for k in keys if k not in j]
        assert not missing, f"{path}: joints[{i}] lacks {missing}"
    return {"gravity": gravity, "joints": table["joints"]}


@needs_pin
@pytest.mark.parametrize("name", ["two_link", "seven_joint"])
def test_scenario_robots_against_pinocchio(name):
    path = N_JOINTS / f"{name}.toml"
    if not path.exists():
        pytest.skip(f"{path.relative_to(ROOT)} not in this checkout (the n-joint scenario files come with the n-joint plant)")
    robot = robot_from_scenario(path)
    n = len(robot["joints"])
    model = pin_model(robot)
    rng = np.random.default_rng([99, n])
    for k in range(10):
        q, dq, ddq, tau = random_state(rng, n)
        assert_close(ours(robot, q, dq, ddq, tau), pin_dynamics(model, q, dq, ddq, tau), f"{path.name}, state {k}")


# --------------------------------------------------------------------------------------------
# Bad input


def _good_robot() -> dict:
    return cases(3, 0)[0]


def _call(robot, q=None, dq=None, ddq=None, tau=None, n=3):
    z = [0.1] * n
    return _core.chain_dynamics(robot, z if q is None else q, z if dq is None else dq, z if ddq is None else ddq, z if tau is None else tau)


def test_good_robot_is_accepted():
    assert _call(_good_robot())["M"].shape == (3, 3)


@pytest.mark.parametrize("mass", [-1.0, 0.0, float("nan"), float("inf")])
def test_bad_mass_names_the_field(mass):
    robot = _good_robot()
    robot["joints"][1]["mass"] = mass
    with pytest.raises(ValueError, match=r"joints\[1\]\.mass"):
        _call(robot)


def test_zero_axis_names_the_field():
    robot = _good_robot()
    robot["joints"][0]["axis"] = [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match=r"joints\[0\]\.axis"):
        _call(robot)


@pytest.mark.parametrize("field", ["q", "dq", "ddq", "tau"])
@pytest.mark.parametrize("length", [2, 4])
def test_wrong_length_names_the_field(field, length):
    with pytest.raises(ValueError, match=rf"(?<![A-Za-z_]){field}(?![A-Za-z_\[])"):
        _call(_good_robot(), **{field: [0.1] * length})


# --------------------------------------------------------------------------------------------
# Side by side, for debugging: python tests/test_chain_dynamics.py [n] [seed]


def side_by_side(n: int = 3, seed: int = 0) -> None:
    robot, states = cases(n, seed)
    q, dq, ddq, tau = states[0]
    print(f"random chain n = {n}, seed {seed}; gravity {np.round(robot['gravity'], 4).tolist()}")
    for i, j in enumerate(robot["joints"]):
        fields = " ".join(f"{k} {np.round(j[k], 4).tolist()}" for k in ("axis", "origin_xyz", "origin_rpy", "mass", "com"))
        print(f"  joint {i}: {fields}")
    print(f"  q {np.round(q, 4).tolist()}\n  dq {np.round(dq, 4).tolist()}\n  ddq {np.round(ddq, 4).tolist()}\n  tau {np.round(tau, 4).tolist()}")
    ref = pin_dynamics(pin_model(robot), q, dq, ddq, tau) if pin is not None else None
    try:
        got = ours(robot, q, dq, ddq, tau)
    except AttributeError as e:
        got = None
        print(f"(ours unavailable: {e})")
    for k in QUANTITIES:
        a = None if got is None else np.asarray(got[k]).ravel()
        b = None if ref is None else ref[k].ravel()
        err = f"   relative error {rel_err(a, b):.3e}" if a is not None and b is not None else ""
        print(f"\n{k}{' (row-major)' if k == 'M' else ''}:{err}")
        print(f"  {'i':>4} {'ours':>24} {'pinocchio':>24} {'ours - pin':>12}")
        for i in range(n * n if k == "M" else n):
            sa = "-" if a is None else f"{a[i]:.17g}"
            sb = "-" if b is None else f"{b[i]:.17g}"
            d = f"{a[i] - b[i]:.3e}" if a is not None and b is not None else ""
            print(f"  {i:>4} {sa:>24} {sb:>24} {d:>12}")


if __name__ == "__main__":
    side_by_side(*(int(a) for a in sys.argv[1:3]))
