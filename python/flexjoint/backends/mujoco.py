"""MuJoCo plant backend: the flexible joint of eq. 1 as a MuJoCo model (``sim.backend = "mujoco"``).

The model (:func:`model_xml`):

- a motor rotor: a body on a hinge ``motor`` (axis y) with inertia B about the axis and its
  centre of mass on the axis, so gravity does not act on it; a ``motor`` actuator applies tau_m;
- a link: a body on a hinge ``link`` (same axis) whose centre of mass hangs a distance l below
  the axis, with mass m = mgl/(g l) and inertia about the axis m l^2 + I_c = M, so gravity gives
  -mgl sin q (q = 0 hanging down, as g(q) = mgl sin q in eq. 1); l = M g/(2 mgl) puts half of M
  in the point mass;
- viscous motor friction b_v, if the scenario has it, as the motor hinge's damping;
- the joint spring-damper as a fixed tendon of length th - q with stiffness K, damping D and
  rest length 0, so its force K (th - q) + D (th' - q') is the joint torque tau of eq. 1.

MuJoCo integrates with its RK4 integrator at h = Ts/substeps, contacts and constraints off.
The disturbances enter as applied joint forces (``qfrc_applied``): tau_f on the motor hinge,
tau_ext on the link hinge, evaluated by the core (``_core.Disturbances``, the code of its own loop)
at the midpoint t + h/2 of each MuJoCo step (MuJoCo holds applied forces over a step; the
midpoint keeps that second-order accurate).
"""

from __future__ import annotations

import numpy as np

from .. import _core
from ..scenario import ScenarioError

#: Gravity used in the model [m/s^2]; only the product mgl matters.
GRAVITY = 9.81


def model_xml(plant: dict, timestep: float, motor_damping: float = 0.0) -> str:
    """MJCF of the flexible joint for plant parameters ``plant`` (M, mgl, K, D, B).

    Parameters
    ----------
    plant : dict
        The scenario's ``plant`` table.
    timestep : float
        MuJoCo step h [s].
    motor_damping : float
        Viscous motor friction b_v [N m s/rad] (T-eq. 43), as the motor hinge's damping.
    """
    m_link, mgl, k, d, b = plant["M"], plant["mgl"], plant["K"], plant["D"], plant["B"]
    if mgl > 0:
        arm = m_link * GRAVITY / (2 * mgl)
        mass = mgl / (GRAVITY * arm)
    else:
        arm, mass = 0.0, 1.0
    ic = m_link - mass * arm**2
    return f"""<mujoco model="flexjoint">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep!r}" integrator="RK4" gravity="0 0 {-GRAVITY!r}">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
    <body name="rotor">
      <joint name="motor" type="hinge" axis="0 1 0" damping="{motor_damping!r}"/>
      <inertial pos="0 0 0" mass="1" diaginertia="{b!r} {b!r} {b!r}"/>
    </body>
    <body name="link">
      <joint name="link" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 {-arm!r}" mass="{mass!r}" diaginertia="{ic!r} {ic!r} {ic!r}"/>
    </body>
  </worldbody>
  <tendon>
    <fixed name="joint_spring" stiffness="{k!r}" damping="{d!r}" springlength="0 0">
      <joint joint="motor" coef="1"/>
      <joint joint="link" coef="-1"/>
    </fixed>
  </tendon>
  <actuator>
    <motor name="tau_m" joint="motor" gear="1"/>
  </actuator>
</mujoco>
"""


class MujocoPlant:
    """The scenario's plant in MuJoCo, one control period per :meth:`advance`.

    Parameters
    ----------
    scenario : Scenario
        Uses the physical plant (``plant`` with any ``mismatch`` factors), ``disturbance``,
        ``sim.Ts``, ``sim.substeps`` and viscous ``friction``.

    Raises
    ------
    ImportError
        If the ``mujoco`` package is missing (install the ``mujoco`` extra).
    ScenarioError
        For what the model does not represent: a non-ideal ``sensor``, Coulomb ``friction``.
    """

    def __init__(self, scenario):
        try:
            import mujoco
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("sim.backend = \"mujoco\" needs the mujoco package: pip install 'flexjoint[mujoco]'") from e
        self._mj = mujoco
        self.ts = scenario.get("sim.Ts")
        self.substeps = scenario.get("sim.substeps")
        self.h = self.ts / self.substeps
        core = scenario.to_core()
        if core.get("sensor"):
            raise ScenarioError("sensor: the mujoco backend measures the state exactly; set every sensor key to its "
                                "default (no noise, counts_per_rev = 0, delay = 0) or use sim.backend = \"builtin\"")
        friction = core.get("friction") or {}
        if friction.get("coulomb", 0.0):
            raise ScenarioError(f"friction.coulomb = {friction['coulomb']!r}: the mujoco backend models viscous motor "
                                "friction only; allowed values are 0")
        self.xml = model_xml(core["plant"], self.h, motor_damping=friction.get("viscous", 0.0))
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self._motor = self.model.jnt_dofadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "motor")]
        self._link = self.model.jnt_dofadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "link")]
        self._qm = self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "motor")]
        self._ql = self.model.jnt_qposadr[mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, "link")]
        # Evaluated by the core, as its own loop evaluates them at every RK4 stage.
        self.disturbances = _core.Disturbances(scenario.to_toml_dict())

    def reset(self, x0) -> None:
        """Sets (q, q', th, th') at t = 0."""
        self._mj.mj_resetData(self.model, self.data)
        self.data.qpos[self._ql], self.data.qvel[self._link] = x0[0], x0[1]
        self.data.qpos[self._qm], self.data.qvel[self._motor] = x0[2], x0[3]
        self.data.time = 0.0
        self._mj.mj_forward(self.model, self.data)

    def state(self) -> np.ndarray:
        """(q, q', th, th') now; NaN once MuJoCo has met a bad acceleration.

        MuJoCo answers a non-finite or huge acceleration (beyond ``mjMAXVAL``) by resetting the
        simulation to its initial state; NaN makes the loop report the divergence instead.
        """
        d = self.data
        if d.warning[self._mj.mjtWarning.mjWARN_BADQACC].number > 0:
            return np.full(4, np.nan)
        return np.array([d.qpos[self._ql], d.qvel[self._link], d.qpos[self._qm], d.qvel[self._motor]])

    def advance(self, t: float, tau_m: float) -> None:
        """One control period from ``t``: tau_m held, ``substeps`` MuJoCo RK4 steps."""
        d, h = self.data, self.h
        d.ctrl[0] = tau_m
        for j in range(self.substeps):
            tau_f, tau_ext = self.disturbances.at(t + (j + 0.5) * h)
            d.qfrc_applied[self._motor] = tau_f
            d.qfrc_applied[self._link] = tau_ext
            self._mj.mj_step(self.model, d)
