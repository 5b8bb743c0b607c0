"""Execution targets of a grasp: the joint targets that make a position-servoed hand hold it.

A grasp record says where the fingertips touch; a real hand executes it with its position servos.
Its :class:`ExecutionTargets` (computed by :func:`firmopt.robots.execution_targets`, stored in
the :class:`~firmopt.grasp.Grasp` record) are, in the hand's actuated order:

* ``grasp_qpos`` — the synthesized joint angles ``q`` (fingertips on the surface);
* ``squeeze_qpos`` — ``q + K^-1 tau``: a servo of stiffness ``K`` commanded there and held at ``q``
  by the object exerts ``tau = J(q)^T f*``, the torques that press the contacts with the grasp's
  balanced internal forces ``f*`` (:func:`firmopt.grip.internal_grip`), scaled so their normal
  forces sum to ``grip`` times the object's weight;
* ``pregrasp_qpos`` — ``q`` opened back against the squeeze direction (each finger moves its
  contact away from the object) by ``pregrasp`` rad at the joint that moves most.

The load budget: the normal forces of a pinch whose friction ``mu`` carries a load ``L`` sum to at
least ``L / mu``; the squeeze is :data:`GRIP_BUDGET` = (weight + :data:`DISTURBANCE` weights) /
:data:`MU_DESIGN`, raised to what the servoed fingers need to resist a push of :data:`DISTURBANCE`
weights along each object axis at friction :data:`MU_DISTURBANCE` (the compliant response of
:mod:`firmopt.robots.compliance`: a finger the push moves away from unloads, so a rigid-body force
budget is not enough) times the safety factor :data:`DISTURBANCE_MARGIN`, and cut to what the
hand's effort limits allow. A grasp whose limits do not
allow :data:`MIN_GRIP` = weight / :data:`MU_DESIGN` is not executable (``within_limits`` False),
and one whose limits do not allow the push's squeeze does not resist it (``resists_disturbance``
False); synthesis resamples the first and looks a few attempts further for a grasp without the
second (``GraspSynthesis(disturbance_retries=)``).

All arrays are plain data (SI units: rad, N m, N; forces in the object frame, exerted by the
fingers on the object), so a record keeps them without the hand model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .validation import frozen_array

__all__ = ["ExecutionTargets", "GRAVITY", "GRIP_BUDGET", "DISTURBANCE", "DISTURBANCE_MARGIN", "MIN_GRIP", "MU_DESIGN",
           "MU_DISTURBANCE", "PREGRASP"]

#: Standard gravity (m/s^2): weights are ``m * GRAVITY``.
GRAVITY = 9.81
#: Disturbance the squeeze must resist on top of the weight, in weights (the six-direction test's
#: 10 m N is about one weight).
DISTURBANCE = 1.0
#: Friction coefficient the squeeze is sized for (the lowest friction the issue-13 targets ask a hand to hold at).
MU_DESIGN = 0.3
#: Friction coefficient at which the squeeze must resist the :data:`DISTURBANCE` push along each
#: object axis (the friction of issue 13's six-direction requirement).
MU_DISTURBANCE = 0.6
#: Safety factor on the squeeze that resists the :data:`DISTURBANCE` push (the squeeze is raised to
#: this multiple of the least one, as far as the effort limits allow). The sizing is quasi-static,
#: but the six-direction test's push ramps up within about one period of the object oscillating on
#: the grip's springs, and a load applied that fast deflects a spring-mass system by up to twice its
#: static deflection (the dynamic amplification of a suddenly applied load); the linear model also
#: leaves out the fingertips rolling and the normals turning. Whether the grasp resists at all
#: (``ExecutionTargets.resists_disturbance``) is still judged at the least squeeze.
DISTURBANCE_MARGIN = 2.0
#: Sum of the contact normal forces of the squeeze, in multiples of the object's weight ``m g``.
GRIP_BUDGET = (1.0 + DISTURBANCE) / MU_DESIGN
#: The least squeeze (weights) an executable grasp gets within the effort limits: the weight alone.
MIN_GRIP = 1.0 / MU_DESIGN
#: Opening (rad) of the pregrasp at the joint that moves most.
PREGRASP = 0.2


@dataclass(frozen=True, eq=False)
class ExecutionTargets:
    """Joint targets of a grasp for a position-servoed hand (see the module docstring).

    Attributes
    ----------
    pregrasp_qpos, grasp_qpos, squeeze_qpos : (n_act,) ndarray
        Servo targets (rad, the hand's actuated order), clipped to the joint limits.
    tau : (n_act,) ndarray
        Actuated joint torques ``J(q)^T f*`` (N m) the squeeze exerts at ``grasp_qpos``.
    forces : (n, 3) ndarray
        The contact forces ``f*`` (N, object frame, exerted on the object; zero net wrench).
    effort : (n_act,) ndarray
        The hand's joint effort limits (N m) the torques were checked against.
    kp : (n_act,) ndarray
        Servo stiffness (N m/rad) the squeeze offset was computed with.
    grip : float
        Sum of the normal forces in multiples of the object's weight (the budget cut to the limits;
        ``extras`` holds ``grip_budget``, ``grip_limit``, the largest multiple within them, and
        ``grip_disturbance``, the least multiple that resists the axis pushes, None if none does, and
        ``disturbance_margin``, the factor the squeeze was raised to above it).
    weight : float
        The object's weight ``m g`` (N).
    clipped : tuple of str
        Actuated joints whose squeeze target was cut at a joint limit (the servo then exerts less
        than ``tau``).
    grip_status : str
        :data:`firmopt.grip.GRIP_STATUSES` of the internal force.
    """

    pregrasp_qpos: np.ndarray
    grasp_qpos: np.ndarray
    squeeze_qpos: np.ndarray
    tau: np.ndarray
    forces: np.ndarray
    effort: np.ndarray
    kp: np.ndarray
    grip: float
    weight: float
    clipped: tuple[str, ...] = ()
    grip_status: str = "balanced"
    extras: dict = field(default_factory=dict)

    def __post_init__(self):
        q = frozen_array(self.grasp_qpos, "ExecutionTargets.grasp_qpos")
        if q.ndim != 1:
            raise ValueError(f"ExecutionTargets.grasp_qpos must be 1-D, got shape {q.shape}")
        object.__setattr__(self, "grasp_qpos", q)
        for name in ("pregrasp_qpos", "squeeze_qpos", "tau", "effort", "kp"):
            object.__setattr__(self, name, frozen_array(getattr(self, name), f"ExecutionTargets.{name}", q.shape))
        forces = frozen_array(self.forces, "ExecutionTargets.forces")
        if forces.ndim != 2 or forces.shape[1] != 3:
            raise ValueError(f"ExecutionTargets.forces must have shape (n, 3), got {forces.shape}")
        object.__setattr__(self, "forces", forces)
        object.__setattr__(self, "clipped", tuple(str(c) for c in self.clipped))

    @property
    def torque_ratio(self) -> np.ndarray:
        """``|tau| / effort`` per actuated joint (> 1: the servo cannot exert the squeeze)."""
        return np.abs(self.tau) / self.effort

    @property
    def within_limits(self) -> bool:
        """Every joint torque within its effort limit."""
        return bool(np.all(self.torque_ratio <= 1.0))

    @property
    def resists_disturbance(self) -> bool:
        """The squeeze is at least the one that resists the axis pushes (``extras["grip_disturbance"]``,
        None when no squeeze does; True for targets computed without it)."""
        if "grip_disturbance" not in self.extras:
            return True
        need = self.extras["grip_disturbance"]
        return need is not None and float(need) <= self.grip * (1.0 + 1e-9)

    def to_dict(self) -> dict:
        """Plain data (lists), the record's ``targets`` field."""
        return {
            "pregrasp_qpos": self.pregrasp_qpos.tolist(),
            "grasp_qpos": self.grasp_qpos.tolist(),
            "squeeze_qpos": self.squeeze_qpos.tolist(),
            "tau": self.tau.tolist(),
            "forces": self.forces.tolist(),
            "effort": self.effort.tolist(),
            "kp": self.kp.tolist(),
            "grip": float(self.grip),
            "weight": float(self.weight),
            "clipped": list(self.clipped),
            "grip_status": self.grip_status,
            "extras": dict(self.extras),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "ExecutionTargets":
        """Inverse of :meth:`to_dict` (ValueError naming a missing field)."""
        if not isinstance(d, dict):
            raise ValueError(f"execution targets must be a JSON object, got {type(d).__name__}")
        required = ("pregrasp_qpos", "grasp_qpos", "squeeze_qpos", "tau", "forces", "effort", "kp", "grip", "weight")
        missing = [k for k in required if k not in d]
        if missing:
            raise ValueError(f"execution targets lack {', '.join(missing)}")
        return cls(**{k: d[k] for k in required}, clipped=tuple(d.get("clipped", ())),
                   grip_status=str(d.get("grip_status", "balanced")), extras=dict(d.get("extras") or {}))
