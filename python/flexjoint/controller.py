"""The per-step controller for your own loop (hardware, another simulator, a plant backend).

A module of its own, below :mod:`flexjoint.api` and :mod:`flexjoint.backends`, which both use it.
"""

from __future__ import annotations

import enum
import numbers
from pathlib import Path
from typing import Any, overload

import numpy as np

from . import _core
from .chain import ChainScenario
from .scenario import Scenario, ScenarioError, as_scenario


class FaultStatus(enum.IntEnum):
    """What a step of :class:`Controller` found (the codes of the core's ``FaultStatus``).

    See docs/deploy_faults.md: a fault latches until :meth:`Controller.reset`.
    """

    OK = 0
    #: A measured component is not finite or beyond ``safety.max_*``.
    BAD_MEASUREMENT = 1
    #: ``t`` is not finite or does not advance by Ts within ``safety.time_tolerance``.
    BAD_TIME = 2
    #: A signal of the step came out non-finite.
    BAD_SIGNAL = 3
    #: A fault found by an earlier step holds.
    LATCHED = 4


_STATE_ARGS = ("q", "dq", "th", "dth")
#: Types taken as they are (``type(True)`` is bool, which is not among them).
_PLAIN = (float, int)


def _real(name: str, value: Any) -> float:
    """``value`` as a float if it is a real number (Python's or numpy's); a TypeError naming
    ``name`` otherwise. Strings, None and bools are refused, never converted."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"Controller.step: {name} must be a real number, got {type(value).__name__} {value!r}")
    return float(value)


class Controller:
    """The scenario's controller, one period per call, for your own loop (hardware, MuJoCo, ...).

    Call :meth:`step` every ``Ts`` seconds with the measured state; apply the returned motor
    torque with a zero-order hold. The simulator uses the same code, so both give the same
    torques for the same measurements.

    The step is fault-safe (docs/deploy_faults.md): a measurement that is not finite or beyond
    the scenario's ``safety`` bounds, a time that does not advance by ``Ts``, or a non-finite
    signal is a fault; the torque stays finite (``safety.policy``), :attr:`status` says why, and
    the fault holds until :meth:`reset`.

    Examples
    --------
    >>> ctrl = flexjoint.Controller(flexjoint.load_scenario("scenarios/paper/proposed_both.toml"))
    >>> tau_m = ctrl.step(0.0, q=0.0, dq=0.0, th=0.0, dth=0.0)
    >>> tau_m = ctrl.step(ctrl.Ts, [0.0, 0.0, 0.0, 0.0])
    >>> ctrl.status
    <FaultStatus.OK: 0>
    """

    def __new__(cls, scenario: Scenario | ChainScenario | str | Path):
        # A robot with n joints gets the ChainController (same calls, one value per joint).
        if cls is Controller and isinstance(as_scenario(scenario, chains=True), ChainScenario):
            return super().__new__(ChainController)
        return super().__new__(cls)

    def __init__(self, scenario: Scenario | str | Path):
        self.scenario = as_scenario(scenario)
        try:
            self._core = _core.CoreController(self.scenario.to_toml_dict())
        except ValueError as e:
            raise ScenarioError(str(e)) from None

    @property
    def Ts(self) -> float:
        """Sample period [s]."""
        return self.scenario.get("sim.Ts")

    def reset(self) -> None:
        """Back to the initial state with no fault; the next call to :meth:`step` is t0."""
        self._core.reset()

    @overload
    def step(self, t: float, q: float, dq: float, th: float, dth: float) -> float: ...

    @overload
    def step(self, t: float, q: Any) -> float: ...

    def step(self, t, q=None, dq=None, th=None, dth=None, *, x=None) -> float:
        """Motor torque tau_m [N m] for the measurement at time ``t`` [s]; always finite.

        Takes ``step(t, q, dq, th, dth)`` or ``step(t, x)`` with ``x = (q, dq, th, dth)`` of
        length 4 (a sequence or an array; also as ``x=``). Every number must be a real number
        (Python's or numpy's); anything else raises TypeError naming the argument. A fault
        (:attr:`status`) returns the torque of ``safety.policy``.
        """
        if x is None and type(t) in _PLAIN and type(q) in _PLAIN and type(dq) in _PLAIN and type(th) in _PLAIN \
                and type(dth) in _PLAIN:
            # Plain Python numbers, the usual call: no ABC checks (they cost ~10x the step itself).
            return self._core.step(float(t), float(q), float(dq), float(th), float(dth))
        t = _real("t", t)
        if x is None and dq is None and th is None and dth is None and q is not None and not isinstance(q, numbers.Real):
            x = q
        elif x is not None and q is not None:
            raise TypeError("Controller.step: give either q, dq, th, dth or x, not both")
        if x is None:
            values = [_real(n, v) for n, v in zip(_STATE_ARGS, (q, dq, th, dth))]
            return self._core.step(t, *values)
        if isinstance(x, (str, bytes)) or not hasattr(x, "__len__"):
            raise TypeError(f"Controller.step: x must be a sequence of 4 real numbers (q, dq, th, dth), "
                            f"got {type(x).__name__} {x!r}")
        if len(x) != 4:
            raise TypeError(f"Controller.step: x must hold 4 numbers (q, dq, th, dth), got {len(x)}")
        q_, dq_, th_, dth_ = (_real(f"x[{i}]", v) for i, v in enumerate(x))
        return self._core.step(t, q_, dq_, th_, dth_)

    @property
    def status(self) -> FaultStatus:
        """``FaultStatus.OK``, or the cause of the fault that holds until :meth:`reset`."""
        return FaultStatus(self._core.status())

    @property
    def last(self) -> dict:
        """Signals of the last step: q_d, th_d, tau, u0, u_d, tau_m, sigma, dhat, and its
        ``status`` (a :class:`FaultStatus`; ``LATCHED`` after the step that found a fault)."""
        out = self._core.last()
        out["status"] = FaultStatus(out["status"])
        return out

    def dob_filters(self) -> dict | None:
        """The discretised DOB filters ``{"Q": (A, B, C, D), "QGinv": (A, B, C, D)}``."""
        return self._core.dob_filters()


def _joint_values(name: str, value: Any, n: int) -> np.ndarray:
    """``value`` as n floats (a sequence or an array of real numbers, one per joint); a
    TypeError naming ``name`` otherwise. Strings and bools are refused, never converted."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise TypeError(f"Controller.step: {name} must be a sequence of {n} real numbers (one per joint), "
                        f"got {type(value).__name__} {value!r}")
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        raise TypeError(f"Controller.step: {name} must hold real numbers, got dtype {array.dtype}")
    if array.shape != (n,):
        raise TypeError(f"Controller.step: {name} must hold {n} numbers (one per joint), got shape {array.shape}")
    return array.astype(np.float64)


class ChainController(Controller):
    """The controller of a robot with n joints (a scenario with ``[[joints]]``), one period per
    call: one composite controller per joint, with that joint's gains and nominal model
    (docs/theory.md, "n joints"). ``flexjoint.Controller`` of a chain scenario returns one.

    Call :meth:`step` every ``Ts`` seconds with the measured joints; apply the returned motor
    torques (one per joint) with a zero-order hold. The simulated chain uses the same code, so
    both give the same torques for the same measurements.

    A fault is the robot's (docs/deploy_faults.md): the first joint with a bad time or
    measurement stops every joint, before any steps; all return their ``safety.policy``
    torque until :meth:`reset`. :attr:`status` says why and :attr:`fault_joint` which joint.

    Examples
    --------
    >>> ctrl = flexjoint.Controller(flexjoint.load_scenario("scenarios/n_joints/two_link.toml"))
    >>> tau_m = ctrl.step(0.0, q=[0.0, 0.0], dq=[0.0, 0.0], th=[0.0, 0.0], dth=[0.0, 0.0])
    >>> tau_m.shape
    (2,)
    """

    def __init__(self, scenario: ChainScenario | str | Path):
        scenario = as_scenario(scenario, chains=True)
        if not isinstance(scenario, ChainScenario):
            raise ScenarioError(f"{scenario.name}: ChainController takes a scenario with [[joints]]; use Controller")
        self.scenario = scenario
        try:
            self._core = _core.CoreChainController(scenario.raw)
        except ValueError as e:
            raise ScenarioError(str(e)) from None

    @property
    def Ts(self) -> float:
        """Sample period [s]."""
        return self.scenario.ts

    @property
    def n_joints(self) -> int:
        return self.scenario.n_joints

    def step(self, t, q=None, dq=None, th=None, dth=None, *, x=None) -> np.ndarray:  # type: ignore[override]
        """Motor torques tau_m [N m], one per joint, for the measurement at time ``t`` [s];
        always finite.

        Takes ``step(t, q, dq, th, dth)`` with one value per joint in each, or ``step(t, x)``
        with ``x`` of shape (4, n): the rows q, dq, th, dth (also as ``x=``). A fault
        (:attr:`status`) returns every joint's ``safety.policy`` torque.
        """
        t = _real("t", t)
        n = self.n_joints
        if x is None and dq is None and th is None and dth is None and q is not None:
            x = q
        elif x is not None and q is not None:
            raise TypeError("Controller.step: give either q, dq, th, dth or x, not both")
        if x is not None:
            if isinstance(x, (str, bytes)) or not hasattr(x, "__len__") or len(x) != 4:
                raise TypeError(f"Controller.step: x must hold 4 rows (q, dq, th, dth) of {n} numbers each")
            rows = [_joint_values(f"x[{i}]", row, n) for i, row in enumerate(x)]
        else:
            missing = [name for name, v in zip(_STATE_ARGS, (q, dq, th, dth)) if v is None]
            if missing:
                raise TypeError(f"Controller.step: missing {', '.join(missing)}")
            rows = [_joint_values(name, v, n) for name, v in zip(_STATE_ARGS, (q, dq, th, dth))]
        return self._core.step(t, *rows)

    @property
    def fault_joint(self) -> int | None:
        """The joint whose input or signal caused the latched fault, or None."""
        return self._core.fault_joint()

    def dob_filters(self, joint: int = 0) -> dict | None:  # type: ignore[override]
        """One joint's discretised DOB filters ``{"Q": (A, B, C, D), "QGinv": (A, B, C, D)}``."""
        return self._core.dob_filters(joint)
