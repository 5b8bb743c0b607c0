"""The MuJoCo settings that make Coulomb friction faithful: the one place they are chosen.

A friction validation is only worth something if the simulator holds an object exactly when
Coulomb's law says it can: a pinch with grip force ``F`` per pad holding weight ``W`` must hold
for ``mu > W / (2 F)`` and slip below it. With the settings below the simulated critical friction
of every analytic case (a box pinch, three pads around a sphere on, above and below the equator, a
pinch under graded lateral pulls, a shaken pinch) matches its closed form within the tolerance
``tests/test_validate_physics.py::test_simulated_critical_friction_matches_the_closed_form``
asserts for it; that test bisects each case and prints the deviation (``-rP`` shows it). For a
lift, ``mu*`` is taken at ``g + a_max`` of the raise, or ``g - a_max`` where the pads push the
object up.

MuJoCo's defaults (pyramidal cone, ``impratio = 1``, no noslip) are not faithful: the equatorial
ring drops at 1.25 mu* and a pinch at 1.25 mu* creeps more than 5 mm during the raise
(``test_mujoco_defaults_are_not_faithful``).

``cone = "elliptic"``
    The exact (quadratic) Coulomb cone instead of a pyramid, so the friction limit does not
    depend on the direction of slip in the tangent plane.
``noslip_iterations = 10``
    A post-processing pass that removes the creep soft frictional constraints otherwise allow.
``impratio = 10``
    Frictional constraints ten times stiffer than normal ones: the friction force reaches its
    limit before the object moves visibly.
``condim = 4``
    Sliding plus torsional friction (a soft-finger patch), with the torsional coefficient
    ``mu * torsional_radius``: the torque a contact patch of radius 1 mm resists, so a pinched
    object does not spin freely about the pinch axis.
``solref = (0.01, 1)``
    Contact time constant 10 ms, critically damped (five time steps: stable and stiff).
``solver = "newton"``, ``integrator = "implicitfast"``, ``timestep = 0.002``
    Exact constraint solves, implicit actuator damping (stiff lift servo), 2 ms steps.
``touch_margin = 1 mm``
    Pads within 1 mm count as touching (a distance query, no force): a sliding contact in
    MuJoCo's convex model separates slightly, and "pads in contact" must not flicker while an
    object slips.
Pads
    Small spheres (radius 5 mm, mass 0.05 kg, gravity-compensated) on prismatic joints along the
    inward normal, force controlled, starting exactly on the surface; the retract travel (0.5 mm)
    is much shorter than the advance travel (15 mm): a pad pushed back meets its stop at once
    (a disturbance along a normal then moves the object less than the strict tolerance,
    ``test_shake_directions_in_the_contact_plane_are_retained_only_above_their_mu_star``), while
    a pad left behind keeps following the object.

:class:`Physics` records these values (every trial record carries ``Physics.to_dict()``) and
:func:`apply_physics` writes them into an ``mujoco.MjSpec``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import mujoco

from ..validation import check_int, check_positive

__all__ = ["Physics", "DEFAULT_PHYSICS", "apply_physics", "geom_friction"]

_CONES = {"elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC, "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL}
_SOLVERS = {"newton": mujoco.mjtSolver.mjSOL_NEWTON, "cg": mujoco.mjtSolver.mjSOL_CG, "pgs": mujoco.mjtSolver.mjSOL_PGS}
_INTEGRATORS = {
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}


@dataclass(frozen=True)
class Physics:
    """Simulator settings of a validation trial (see the module docstring for why each value).

    Parameters
    ----------
    timestep : float
        Integration step, s.
    cone : {"elliptic", "pyramidal"}
        Friction cone model.
    impratio : float
        Ratio of frictional to normal constraint impedance (elliptic cones).
    noslip_iterations : int
        Iterations of MuJoCo's noslip post-processor (0 disables it).
    solver : {"newton", "cg", "pgs"}
        Constraint solver.
    integrator : {"implicitfast", "implicit", "euler", "rk4"}
        Time integrator.
    iterations : int
        Maximum constraint-solver iterations per step.
    tolerance : float
        Constraint-solver tolerance.
    condim : {1, 3, 4, 6}
        Contact dimensionality of pads and object (4: sliding + torsional friction).
    torsional_radius : float
        Torsional friction coefficient per unit ``mu`` (m): the patch radius of a soft finger.
    solref : tuple of float
        Contact ``(time constant s, damping ratio)``.
    solimp : tuple of float
        Contact impedance ``(d0, dwidth, width m, midpoint, power)``.
    pad_radius, pad_mass : float
        Contact pad sphere radius (m) and mass (kg).
    pad_advance, pad_retract : float
        Pad travel (m) along the inward normal from the touching position: forward (following an
        object that moves away) and backward (pushed by the object) before the joint stop.
    mount_mass : float
        Mass of the hand mount (kg), gravity-compensated.
    servo_frequency : float
        Natural frequency (Hz) of the critically damped vertical lift servo.
    touch_margin : float
        A pad closer than this (m) to the object counts as in contact (a geometric check, no
        force). Needed because MuJoCo's convex contact model lets a *sliding* contact separate
        slightly (the normal velocity grows with mu x slip speed), so a slipping pad flickers in
        and out of contact although it stays on the surface.
    """

    timestep: float = 0.002
    cone: str = "elliptic"
    impratio: float = 10.0
    noslip_iterations: int = 10
    solver: str = "newton"
    integrator: str = "implicitfast"
    iterations: int = 100
    tolerance: float = 1e-8
    condim: int = 4
    torsional_radius: float = 1e-3
    solref: tuple[float, float] = (0.01, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    pad_radius: float = 0.005
    pad_mass: float = 0.05
    pad_advance: float = 0.015
    pad_retract: float = 0.0005
    mount_mass: float = 1.0
    servo_frequency: float = 8.0
    touch_margin: float = 1e-3

    def __post_init__(self):
        for name, table in (("cone", _CONES), ("solver", _SOLVERS), ("integrator", _INTEGRATORS)):
            if getattr(self, name) not in table:
                raise ValueError(f"Physics.{name} must be one of {sorted(table)}, got {getattr(self, name)!r}")
        if self.condim not in (1, 3, 4, 6):
            raise ValueError(f"Physics.condim must be one of 1, 3, 4, 6, got {self.condim!r}")
        for name in ("timestep", "impratio", "tolerance", "torsional_radius", "pad_radius", "pad_mass",
                     "pad_advance", "pad_retract", "mount_mass", "servo_frequency", "touch_margin"):
            object.__setattr__(self, name, check_positive(getattr(self, name), f"Physics.{name}"))
        for name in ("noslip_iterations", "iterations"):
            object.__setattr__(self, name, check_int(getattr(self, name), f"Physics.{name}", low=0))
        if len(self.solref) != 2 or self.solref[0] < 2 * self.timestep:
            raise ValueError(
                f"Physics.solref must be (time constant >= 2 * timestep = {2 * self.timestep:g} s, damping), "
                f"got {self.solref!r}"
            )
        if len(self.solimp) != 5:
            raise ValueError(f"Physics.solimp must have 5 entries, got {self.solimp!r}")
        object.__setattr__(self, "solref", tuple(float(v) for v in self.solref))
        object.__setattr__(self, "solimp", tuple(float(v) for v in self.solimp))

    def replace(self, **changes) -> "Physics":
        """A copy with some settings changed (validated again)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            raise ValueError(f"unknown Physics settings {sorted(unknown)}; known: {[f.name for f in fields(self)]}")
        return Physics(**{**asdict(self), **changes})

    def to_dict(self) -> dict:
        """Plain-data record of every setting (stored with each trial)."""
        d = asdict(self)
        d["mujoco"] = mujoco.__version__
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Physics":
        return cls(**{f.name: d[f.name] for f in fields(cls) if f.name in d})


DEFAULT_PHYSICS = Physics()


def apply_physics(spec: mujoco.MjSpec, physics: Physics, gravity: float = 9.81) -> None:
    """Write the solver options of ``physics`` into ``spec`` (gravity along world -z)."""
    opt = spec.option
    opt.timestep = physics.timestep
    opt.cone = _CONES[physics.cone]
    opt.impratio = physics.impratio
    opt.noslip_iterations = physics.noslip_iterations
    opt.solver = _SOLVERS[physics.solver]
    opt.integrator = _INTEGRATORS[physics.integrator]
    opt.iterations = physics.iterations
    opt.tolerance = physics.tolerance
    opt.gravity = [0.0, 0.0, -float(gravity)]


def geom_friction(physics: Physics, mu: float) -> list[float]:
    """MuJoCo ``geom.friction`` (sliding, torsional, rolling) for Coulomb coefficient ``mu``."""
    return [float(mu), float(mu) * physics.torsional_radius, 0.0]
