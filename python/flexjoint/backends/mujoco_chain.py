"""A chain of n flexible joints as a MuJoCo model, for cross-validating the core's chain plant.

The core integrates Spong's reduced model (docs/theory.md, "n joints", T-eq. 62):

```text
M(q) q'' + C(q, q') q' + g(q) = K (th - q) + D (th' - q') + tau_ext     (links)
B th'' + K (th - q) + D (th' - q') = tau_m + tau_f                       (motors)
```

with K, D, B diagonal. :func:`chain_model_xml` writes the same equations as MJCF:

- **the links** are nested bodies, base to tip, each on a hinge: body i sits at
  ``origin_xyz`` in body i-1 (the world for the first) and is turned by ``origin_rpy`` written
  as MJCF ``euler`` with ``<compiler eulerseq="XYZ">``: upper-case letters are MuJoCo's fixed
  (extrinsic) axes, so the rotations about x, then y, then z compose to
  R = Rz(yaw) Ry(pitch) Rx(roll), URDF's convention and the core's. The hinge sits at the
  body's origin with the joint's ``axis`` (MuJoCo normalises it, as the core does), so the
  body's frame is the joint's frame after its rotation, the frame in which the scenario gives
  the link's ``com`` and ``inertia``;
- **each link's inertia** is ``<inertial pos=com mass=mass fullinertia="ixx iyy izz ixy ixz iyz">``:
  MJCF's ``fullinertia`` takes the tensor's elements in exactly the scenario's order, about the
  centre of mass at ``pos``, in the body's axes (MuJoCo diagonalises it; the principal frame is
  its business). ``inertiafromgeom="false"``: the model has no geoms, nothing else adds mass;
- **the rotors** are bodies of their own, each on a hinge attached to the *world*, not to the
  link before it. In the reduced model a rotor's kinetic energy is 1/2 B_i th_i'^2 alone (the
  gyroscopic coupling of a rotor carried by the links is what the reduced model neglects);
  a rotor that moved with the links would add its mass to theirs and couple th'' to q''. Each
  has inertia B_i about its hinge (axis z; any axis would do, nothing else touches it) and its
  centre of mass on the axis, so gravity gives it no torque. Their dofs come after the links'
  in MuJoCo's dof order, and M of the whole model is block-diagonal: the links' M(q) and diag(B);
- **the transmissions** are fixed tendons, one per joint, of length th_i - q_i (coefficient
  +1 on rotor hinge i, -1 on link hinge i) with stiffness K_i, damping D_i and rest length 0
  (``springlength="0 0"``): MuJoCo's passive tendon force -K_i L - D_i L' gives
  -(K (th - q) + D (th' - q'))_i on the rotor and +(...)_i on the link, the joint torque tau_i;
- **the motor torques** are one ``<motor>`` actuator per rotor hinge, gear 1, unlimited;
  ``tau_f`` and ``tau_ext`` enter as applied joint forces (``qfrc_applied``) on the rotor and
  link hinges (:class:`MujocoChain`);
- **gravity** is ``robot.gravity`` (default [0, 0, -9.81] m/s^2, as the core's);
- **the integrator** is MuJoCo's RK4 at the given step, contacts and constraints disabled (the
  model has neither limits nor geoms; nothing but the equations above acts).

MuJoCo holds the applied forces over a step; :class:`MujocoChain` evaluates the disturbances
at the step's midpoint, which keeps that second-order accurate (as
:mod:`flexjoint.backends.mujoco` does for one joint). The disturbances are each joint's own, as
the core reads them: joint i's one-link scenario (:func:`joint_scenario`, the shared tables
overlaid by the joint's) evaluated by the core's code (``_core.Disturbances``).

``tests/test_mujoco_chain.py`` checks the model (M and C q' + g of the link dofs against
``_core.chain_dynamics``) and replays the built-in simulator's runs on it (docs/backends.md,
"n joints").
"""

from __future__ import annotations

import numpy as np

from .. import _core
from ..chain_tables import JOINT_KEYS, joint_scenario, robot_of
from ..errors import ScenarioError

__all__ = ["JOINT_KEYS", "MujocoChain", "chain_model_xml", "joint_scenario", "robot_of"]

def _f(values) -> str:
    return " ".join(repr(float(v)) for v in np.atleast_1d(values))


def chain_model_xml(raw_scenario: dict, timestep: float) -> str:
    """MJCF of a chain scenario's plant (its ``[robot]`` and ``[[joints]]`` tables) in the
    reduced model's form; see the module's docstring for each element.

    Names: link bodies and hinges ``link{i}``, rotor bodies and hinges ``rotor{i}``, tendons
    ``joint{i}``, actuators ``tau_m{i}``, for joint i = 0 ... n-1.
    """
    robot = robot_of(raw_scenario)
    indent = "    "
    links, close = [], []
    for i, j in enumerate(robot["joints"]):
        pad = indent * (i + 2)
        links += [
            f'{pad}<body name="link{i}" pos="{_f(j["origin_xyz"])}" euler="{_f(j["origin_rpy"])}">',
            f'{pad}  <joint name="link{i}" type="hinge" axis="{_f(j["axis"])}"/>',
            f'{pad}  <inertial pos="{_f(j["com"])}" mass="{float(j["mass"])!r}" fullinertia="{_f(j["inertia"])}"/>',
        ]
        close.insert(0, f"{pad}</body>")
    rotors, tendons, actuators = [], [], []
    for i, j in enumerate(robot["joints"]):
        b = float(j["B"])
        rotors += [
            f'    <body name="rotor{i}">',
            f'      <joint name="rotor{i}" type="hinge" axis="0 0 1"/>',
            f'      <inertial pos="0 0 0" mass="1" diaginertia="{b!r} {b!r} {b!r}"/>',
            "    </body>",
        ]
        tendons += [
            f'    <fixed name="joint{i}" stiffness="{float(j["K"])!r}" damping="{float(j["D"])!r}" springlength="0 0">',
            f'      <joint joint="rotor{i}" coef="1"/>',
            f'      <joint joint="link{i}" coef="-1"/>',
            "    </fixed>",
        ]
        actuators.append(f'    <motor name="tau_m{i}" joint="rotor{i}" gear="1"/>')
    body = "\n".join(links + close + rotors)
    return f"""<mujoco model="flexjoint_chain">
  <compiler angle="radian" eulerseq="XYZ" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{float(timestep)!r}" integrator="RK4" gravity="{_f(robot["gravity"])}">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
{body}
  </worldbody>
  <tendon>
{chr(10).join(tendons)}
  </tendon>
  <actuator>
{chr(10).join(actuators)}
  </actuator>
</mujoco>
"""


class MujocoChain:
    """A chain scenario's plant in MuJoCo (:func:`chain_model_xml`), one control period per
    :meth:`advance`.

    Parameters
    ----------
    raw_scenario : dict
        The chain scenario's tables (``ChainScenario.raw``); uses ``[robot]``, ``[[joints]]``,
        ``sim.Ts``, ``sim.substeps`` and each joint's disturbances.
    substeps : int, optional
        MuJoCo steps per control period (default ``sim.substeps``); h = Ts / substeps.
    """

    def __init__(self, raw_scenario: dict, substeps: int | None = None):
        import mujoco

        self._mj = mujoco
        for i in range(len(raw_scenario["joints"])):
            friction = joint_scenario(raw_scenario, i).get("friction", {})
            if friction.get("viscous", 0.0) or friction.get("coulomb", 0.0):
                raise ScenarioError(f"joints[{i}].friction: the MuJoCo chain models no motor friction; "
                                    "allowed is none (viscous = coulomb = 0)")
        sim = raw_scenario.get("sim", {})
        self.ts = float(sim.get("Ts", 1e-4))
        self.substeps = int(substeps or sim.get("substeps", 1))
        self.h = self.ts / self.substeps
        self.n = len(raw_scenario["joints"])
        self.xml = chain_model_xml(raw_scenario, self.h)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)

        def address(name: str) -> tuple[int, int]:
            jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, name)
            return int(self.model.jnt_qposadr[jid]), int(self.model.jnt_dofadr[jid])

        links = [address(f"link{i}") for i in range(self.n)]
        rotors = [address(f"rotor{i}") for i in range(self.n)]
        #: qpos and dof addresses of the link and rotor hinges, joint by joint.
        self.link_qpos, self.link_dof = (np.array(a) for a in zip(*links))
        self.rotor_qpos, self.rotor_dof = (np.array(a) for a in zip(*rotors))
        self.actuators = np.array([mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"tau_m{i}") for i in range(self.n)])
        self.disturbances = [_core.Disturbances(joint_scenario(raw_scenario, i)) for i in range(self.n)]

    def reset(self, q, dq, th, dth) -> None:
        """Sets the state at t = 0 (one array of n values each)."""
        d = self.data
        self._mj.mj_resetData(self.model, d)
        d.qpos[self.link_qpos], d.qvel[self.link_dof] = q, dq
        d.qpos[self.rotor_qpos], d.qvel[self.rotor_dof] = th, dth
        d.time = 0.0
        self._mj.mj_forward(self.model, d)

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q, q', th, th') now; NaN once MuJoCo has met a bad acceleration (it resets the
        simulation then, as :class:`flexjoint.backends.mujoco.MujocoPlant` explains)."""
        d = self.data
        if d.warning[self._mj.mjtWarning.mjWARN_BADQACC].number > 0:
            nan = np.full(self.n, np.nan)
            return nan, nan, nan, nan
        return (d.qpos[self.link_qpos].copy(), d.qvel[self.link_dof].copy(),
                d.qpos[self.rotor_qpos].copy(), d.qvel[self.rotor_dof].copy())

    def disturbance_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(tau_f, tau_ext) of every joint at time t."""
        pairs = np.array([dist.at(t) for dist in self.disturbances])
        return pairs[:, 0], pairs[:, 1]

    def advance(self, t: float, tau_m) -> None:
        """One control period from ``t``: ``tau_m`` (one per joint) held, ``substeps`` MuJoCo RK4
        steps, the disturbances evaluated at each step's midpoint."""
        d, h = self.data, self.h
        d.ctrl[self.actuators] = tau_m
        for k in range(self.substeps):
            tau_f, tau_ext = self.disturbance_at(t + (k + 0.5) * h)
            d.qfrc_applied[self.rotor_dof] = tau_f
            d.qfrc_applied[self.link_dof] = tau_ext
            self._mj.mj_step(self.model, d)
