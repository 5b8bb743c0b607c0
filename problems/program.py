"""The synthesis program: the symbols of one hand-object problem and the terms a user adds.

:class:`SynthesisProgram` declares, as CasADi SX, the decision variables (palm position, unit
quaternion, actuated joint angles, the lifted fingertip centres and, for a mesh, the SDF values
and gradients there, the min-weight slacks), the parameters (the objective's friction ``mu``, the
tangent reference axes, the user's :meth:`~SynthesisProgram.parameter` symbols) and the
expressions built on them (forward kinematics; contacts, normals and the primitive wrench matrix
``W`` by the contact model of :mod:`problems.contacts`). A user adds to it as to a CasADi
``Opti``: :meth:`~SynthesisProgram.subject_to`, :meth:`~SynthesisProgram.minimize` (replaces the
objective), :meth:`~SynthesisProgram.add_cost` (adds to the built-in one),
:meth:`~SynthesisProgram.parameter` and :meth:`~SynthesisProgram.set_value`,
:meth:`~SynthesisProgram.set_initial`. What the program becomes per phase is
:mod:`problems.nlp`'s business; solving it is :mod:`problems.attempts`'.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import casadi as ca
import numpy as np

from firmopt.geometry import quat_to_rot, rot_to_quat
from firmopt.robots import casadi_fk
from firmopt.validation import check_int
from firmopt.wrench import Convention

from .contacts import contact_wrenches

__all__ = ["SynthesisProgram", "Rows", "palm_pose_guess", "as_sx", "free_symbols", "INITIAL_VARIABLES"]

#: The variables an initial guess may set (the lifted ones follow from them by kinematics).
INITIAL_VARIABLES = ("palm_position", "palm_quaternion", "q")


@dataclass(frozen=True)
class Rows:
    """Constraint rows ``lower <= expr <= upper`` (``expr`` a column; bounds one per row)."""

    expr: ca.SX
    lower: np.ndarray
    upper: np.ndarray
    label: str = ""

    @property
    def n(self) -> int:
        return int(self.expr.shape[0])


def palm_pose_guess(palm_pose: Any) -> dict[str, np.ndarray]:
    """Initial values of ``palm_position`` and ``palm_quaternion`` for a 4x4 palm pose (object
    frame): ``prob.set_initial(palm_pose_guess(T))``."""
    T = np.asarray(palm_pose, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"palm_pose must be a finite 4x4 matrix, got shape {T.shape}")
    return {"palm_position": T[:3, 3].copy(), "palm_quaternion": rot_to_quat(T[:3, :3])}


def as_sx(expr: Any, what: str) -> ca.SX:
    """``expr`` as SX (numbers become constants); a ``ValueError`` naming ``what`` for MX or other types."""
    if isinstance(expr, ca.SX):
        return expr
    if not isinstance(expr, (ca.MX, ca.Function)):
        try:
            return ca.SX(ca.DM(np.asarray(expr, dtype=float)))
        except (TypeError, ValueError, NotImplementedError):
            pass
    raise ValueError(f"{what} must be an SX expression of the problem's symbols, got {type(expr).__name__}")


def free_symbols(expr: ca.SX, *inputs: ca.SX) -> str:
    """The symbols of ``expr`` that are not among ``inputs``, named (the first six), or ``""``."""
    names = [str(s) for s in ca.Function("symbols", list(inputs), [expr], {"allow_free": True}).free_sx()]
    return ", ".join(names[:6]) + (" ..." if len(names) > 6 else "")


def _label(expr: ca.SX) -> str:
    text = str(expr)
    return text if len(text) <= 80 else text[:77] + "..."


class SynthesisProgram:
    """Symbols and user terms of a grasp-synthesis program for one hand and one object.

    Parameters
    ----------
    hand : firmopt.robots.Hand
    obj : firmopt.objects.Object
    convention : firmopt.wrench.Convention
        Friction-cone edges, normalization and torque scale of ``W``.
    sdf_backend : str, optional
        Mesh SDF back end (``obj.casadi_sdf(backend)``).

    Attributes
    ----------
    palm_position, palm_quaternion, q : casadi.SX
        Decision variables: palm position (3), quaternion ``(w, x, y, z)`` (4, unit norm by a
        constraint: a singularity-free parameterization of SO(3)), actuated joint angles.
    tip_positions : casadi.SX
        The fingertip sphere centres (3 x n_tips) as decision variables (*lifted*: ``== tips``
        is a constraint). The SDF and everything built on it (contacts, normals, wrenches) read
        them, so the kinematics enter each of those rows once.
    tip_sdf, tip_gradients : casadi.SX
        The object's SDF and its gradient at the lifted centres. When the SDF is a call node (a
        mesh's B-spline) they are decision variables too, tied by equality rows (:attr:`lifted_rows`):
        CasADi's SX Jacobian then differentiates each call node in 3 directions instead of once
        per column colour of every row that uses a normal (``tests/benchmarks/test_bench_synthesis.py``).
    slack, l, alpha : casadi.SX
        The lifted min-weight LP (FRoGGeR) in slack form: ``alpha = l + slack``, ``slack >= 0``
        (bounds) and ``l = (1 - 1'slack) / m``, so ``1'alpha = 1``. The form with ``alpha`` and
        ``l`` as variables and ``alpha >= l`` rows is degenerate where ``l`` saturates at ``1/m``
        (m + 2 active constraints on m + 1 variables: Ipopt's multipliers blow up there).
    mu, reference_axes : casadi.SX
        Parameters: the friction at which ``W`` is built, the tangent reference axes (3 x n_tips,
        fixed per solve).
    tips, palm_rotation : casadi.SX
        Fingertip centres by forward kinematics, the palm's rotation matrix.
    pad_axes : casadi.SX
        The fingertips' pad axes (outward unit vectors, 3 x n_tips) by forward kinematics.
    contact_points, normals, W : casadi.SX
        Contact points (3 x n_tips), inward normals, primitive wrenches (6 x m) at ``mu``.
    m : int
        Number of primitive wrenches, ``n_tips * n_edges``.
    revision : int
        Counts the changes that need a new compilation (constraints, costs, objective, parameters).
    """

    def __init__(self, hand: Any, obj: Any, convention: Convention, sdf_backend: str | None = None):
        self.hand, self.obj, self.convention, self.sdf_backend = hand, obj, convention, sdf_backend
        n_tips = hand.n_tips
        self.m = n_tips * convention.n_edges
        # SX symbols: each program is one SX graph (Coal only runs between solves)
        self.palm_position = ca.SX.sym("palm_position", 3)
        self.palm_quaternion = ca.SX.sym("palm_quaternion", 4)
        self.q = ca.SX.sym("q", hand.n_act)
        self.slack = ca.SX.sym("slack", self.m)
        self.l = (1.0 - ca.sum1(self.slack)) / self.m
        self.alpha = self.l + self.slack
        self.mu = ca.SX.sym("mu")
        self.reference_axes = ca.SX.sym("axes", 3, n_tips)

        R = quat_to_rot(self.palm_quaternion)
        self.palm_rotation = R
        # forward kinematics in the palm frame (self-collision rows live there), then placed by the palm
        tips0, tip_R, palm_p, palm_R = casadi_fk(hand)(ca.DM.eye(4), self.q)
        self.tips = ca.mtimes(R, tips0) + ca.repmat(self.palm_position, 1, n_tips)
        #: each fingertip's pad axis (``Fingertip.pad_axis``) in the object frame (3 x n_tips)
        self.pad_axes = ca.mtimes(R, ca.horzcat(*[ca.mtimes(tip_R[:, 3 * i:3 * i + 3], ca.DM(t.pad_axis))
                                                   for i, t in enumerate(hand.fingertips)]))
        #: every collision shape's origin (3 x n) and rotation (3 x 3n) in the object frame, and in the palm frame
        self.shape_positions = ca.mtimes(R, palm_p) + ca.repmat(self.palm_position, 1, palm_p.shape[1])
        self.shape_rotations = ca.mtimes(R, palm_R)
        self.palm_shape_positions, self.palm_shape_rotations = palm_p, palm_R
        self.tip_positions = ca.SX.sym("tip_positions", 3, n_tips)
        sdf = obj.casadi_sdf(sdf_backend)
        p_sym = ca.MX.sym("p", 3) if sdf.is_a("MXFunction") else ca.SX.sym("p", 3)
        #: the object's SDF and its gradient at a point, one function
        self.sdf_grad = ca.Function("sdf_grad", [p_sym], [sdf(p_sym), ca.gradient(sdf(p_sym), p_sym)])
        d, g = [], []
        for i in range(n_tips):
            di, gi = self.sdf_grad(self.tip_positions[:, i])
            d.append(di)
            g.append(gi)
        d, g = ca.vertcat(*d), ca.horzcat(*g)
        lifted = [ca.vec(self.tip_positions)]
        #: rows tying the lifted SDF values and gradients to the SDF (none for an SX SDF)
        self.lifted_rows: list[ca.SX] = []
        self._lifted_sdf: dict[str, ca.SX] = {}
        if not sdf.is_a("SXFunction"):
            values, gradients = ca.SX.sym("tip_sdf", n_tips), ca.SX.sym("tip_gradients", 3, n_tips)
            self.lifted_rows = [ca.vertcat(values - d, ca.vec(gradients - g))]
            d, g = values, gradients
            lifted += [values, ca.vec(gradients)]
            self._lifted_sdf = {"tip_sdf": values, "tip_gradients": gradients}
        self.tip_sdf, self.tip_gradients = d, g
        W, points, normals = contact_wrenches(n_tips, convention)(self.tip_positions, d, g, self.mu,
                                                                   self.reference_axes)
        self.contact_points, self.normals, self.W = points, normals, W
        #: the decision variables before the weights: palm position, quaternion, q, the lifted ones
        self.hand_variables = ca.vertcat(self.palm_position, self.palm_quaternion, self.q, *lifted)
        #: how many of them are lifted
        self.n_lifted = self.hand_variables.shape[0] - 7 - hand.n_act
        #: variables a program that extends this one appends after the lifted ones (:meth:`extend`;
        #: an arm's joints, :mod:`problems.arm_synthesis`), their bounds, and the rows every phase adds
        self._extension: dict[str, ca.SX] = {}
        self.extension_lower, self.extension_upper = np.zeros(0), np.zeros(0)
        self.extension_rows: list[Rows] = []
        self._numeric_W: ca.Function | None = None
        self._constraints: list[Rows] = []
        self._costs: list[ca.SX] = []
        self._objective: ca.SX | None = None
        self._parameters: list[tuple[str, ca.SX]] = []
        self._values: dict[str, np.ndarray] = {}
        self._initial: dict[str, np.ndarray] = {}
        self.revision = 0

    # ------------------------------------------------------------------ symbols
    @property
    def variables(self) -> dict[str, ca.SX]:
        """The decision variables by name (``alpha`` and ``l`` are expressions of ``slack``; with a
        mesh SDF, ``tip_sdf`` and ``tip_gradients`` are variables too)."""
        return {"palm_position": self.palm_position, "palm_quaternion": self.palm_quaternion, "q": self.q,
                "tip_positions": self.tip_positions, **self._lifted_sdf, **self._extension, "slack": self.slack}

    def extend(self, name: str, symbol: ca.SX, lower, upper) -> None:
        """Append the decision variables ``symbol`` (named ``name``, bounded by ``lower``/``upper``)
        after the lifted ones, for a program that extends this one (:mod:`problems.arm_synthesis`);
        its starting values come from :meth:`extension_start`, its checks from :meth:`extension_failures`."""
        self._extension[name] = symbol
        self.hand_variables = ca.vertcat(self.hand_variables, symbol)
        self.extension_lower = np.concatenate([self.extension_lower, np.broadcast_to(lower, symbol.shape[0])])
        self.extension_upper = np.concatenate([self.extension_upper, np.broadcast_to(upper, symbol.shape[0])])
        self._changed()

    def extension_start(self, palm_pose: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Starting values of the :meth:`extend` variables for a sampled palm pose and ``q`` (none here)."""
        return np.zeros(0)

    def extension_failures(self, x: np.ndarray) -> list[str]:
        """The failed checks of the :meth:`extend` variables at an iterate ``x`` (none here)."""
        return []

    @property
    def parameters(self) -> dict[str, ca.SX]:
        """The parameters by name: ``mu``, ``reference_axes`` and the user's, in the order declared."""
        return {"mu": self.mu, "reference_axes": self.reference_axes, **dict(self._parameters)}

    @property
    def user_parameters(self) -> ca.SX:
        """The user's parameters as one column (``vec`` of each, in the order declared)."""
        return ca.vertcat(*[ca.vec(p) for _, p in self._parameters]) if self._parameters else ca.SX(0, 1)

    @property
    def builtin_objective(self) -> ca.SX:
        """The min-weight phase's own objective, ``-m l`` (what :meth:`add_cost` adds to)."""
        return -self.m * self.l

    @property
    def constraints(self) -> tuple[Rows, ...]:
        """The user's constraints in the order added."""
        return tuple(self._constraints)

    @property
    def costs(self) -> tuple[ca.SX, ...]:
        """The user's cost terms (:meth:`add_cost`) in the order added."""
        return tuple(self._costs)

    @property
    def user_objective(self) -> ca.SX | None:
        """The user's objective (:meth:`minimize`), None for the built-in one."""
        return self._objective

    def numeric_W(self, x: np.ndarray, mu: float, axes: np.ndarray) -> np.ndarray:
        """``W`` (6 x m) at the hand variables of ``x`` (its leading entries), friction and axes."""
        if self._numeric_W is None:
            self._numeric_W = ca.Function("W_num", [self.hand_variables, self.mu, self.reference_axes], [self.W])
        n = self.hand_variables.shape[0]
        return np.asarray(self._numeric_W(x[:n], mu, axes), dtype=float)

    def _checked(self, expr: Any, what: str) -> ca.SX:
        e = as_sx(expr, what)
        known = ca.vertcat(*[ca.vec(v) for v in self.variables.values()])
        foreign = free_symbols(e, known, ca.vertcat(self.mu, ca.vec(self.reference_axes), self.user_parameters))
        if foreign:
            raise ValueError(f"{what} uses symbols that are not this problem's variables or parameters: {foreign}")
        return e

    def _changed(self) -> None:
        self.revision += 1

    # ------------------------------------------------------------------ constraints and costs
    def subject_to(self, expr: Any, lower: Any = None, upper: Any = None) -> int:
        """Add a constraint on the problem's symbols: a CasADi relation (``a <= b``, ``a >= b``,
        ``a == b``, scalar or elementwise) or ``lower <= expr <= upper``. Returns its index (the
        order of :meth:`~problems.result.SynthesisResult.debug`). A constraint added after a
        solve recompiles the programs at the next one."""
        if lower is None and upper is None:
            e = self._checked(expr, "a constraint")
            parts, lows = [], []
            for k in range(e.numel()):
                el = e[k]
                if not (el.n_dep() == 2 and (el.is_op(ca.OP_LE) or el.is_op(ca.OP_LT) or el.is_op(ca.OP_EQ))):
                    raise ValueError("subject_to needs a relation (a <= b, a >= b, a == b) or explicit "
                                     "lower/upper bounds")
                parts.append(el.dep(0) - el.dep(1))
                lows.append(0.0 if el.is_op(ca.OP_EQ) else -np.inf)
            return self._add_constraint(ca.vertcat(*parts), np.array(lows), 0.0, _label(e))
        lo = -np.inf if lower is None else lower
        up = np.inf if upper is None else upper
        e = self._checked(expr, "a constraint")
        return self._add_constraint(e, lo, up, _label(e))

    def _add_constraint(self, e: ca.SX, lo: Any, up: Any, label: str) -> int:
        e = ca.vec(e)
        n = e.shape[0]
        lo = np.broadcast_to(np.asarray(lo, dtype=float), (n,)).copy()
        up = np.broadcast_to(np.asarray(up, dtype=float), (n,)).copy()
        if np.any(lo > up):
            raise ValueError("constraint lower bound exceeds its upper bound")
        self._constraints.append(Rows(e, lo, up, label))
        self._changed()
        return len(self._constraints) - 1

    def minimize(self, expr: Any) -> None:
        """Make the scalar ``expr`` the objective, as ``Opti.minimize``: it replaces the built-in
        objective (and an earlier :meth:`minimize`; :meth:`add_cost` terms still add to it).

        The program keeps its constraints: the lifted min-weight LP at ``mu`` (``W alpha = 0``),
        and the ``m l <= l_target`` row. Include :attr:`builtin_objective` to keep rewarding the
        min weight (``minimize(builtin_objective + c)`` is ``add_cost(c)``), or constrain
        ``m * l`` from below; a grasp is only accepted force-closed. With ``risk_l1`` the L1
        polish (a phase that exists for its objective) does not run."""
        e = self._checked(expr, "the objective")
        if e.numel() != 1:
            raise ValueError(f"the objective must be scalar, got shape {e.shape}")
        self._objective = e
        self._changed()

    def add_cost(self, expr: Any) -> None:
        """Add a scalar cost term to the objective (the built-in one, or :meth:`minimize`'s)."""
        e = self._checked(expr, "a cost term")
        if e.numel() != 1:
            raise ValueError(f"a cost term must be scalar, got shape {e.shape}")
        self._costs.append(e)
        self._changed()

    # ------------------------------------------------------------------ parameters
    def parameter(self, n: int = 1, m: int = 1, name: str | None = None) -> ca.SX:
        """A user parameter (an ``n x m`` SX symbol) for constraints and costs; its value is set
        per solve (:meth:`set_value` or ``solve(parameters=...)``) without recompiling."""
        n, m = check_int(n, "n", low=1), check_int(m, "m", low=1)
        name = f"parameter_{len(self._parameters)}" if name is None else str(name)
        if name in self.parameters or name in self.variables:
            raise ValueError(f"name {name!r} is taken; choose another parameter name")
        p = ca.SX.sym(name, n, m)
        self._parameters.append((name, p))
        self._changed()
        return p

    def _parameter_name(self, parameter: Any) -> str:
        if isinstance(parameter, str):
            if parameter not in dict(self._parameters):
                raise ValueError(f"no parameter named {parameter!r}; the parameters are "
                                 f"{[k for k, _ in self._parameters]}")
            return parameter
        for name, p in self._parameters:
            if isinstance(parameter, ca.SX) and parameter.shape == p.shape and ca.is_equal(parameter, p):
                return name
        raise ValueError("set_value takes a parameter made by parameter() (or its name)")

    def set_value(self, parameter: Any, value: Any) -> None:
        """Set a user parameter's value (kept for the following solves)."""
        name = self._parameter_name(parameter)
        self._values[name] = self._parameter_value(name, value)

    def _parameter_value(self, name: str, value: Any) -> np.ndarray:
        shape = dict(self._parameters)[name].shape
        message = f"the value of parameter {name!r} must be finite numbers of shape {shape}, got {value!r}"
        try:
            v = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(message) from None
        if v.size == 1:
            v = np.full(shape, float(v.reshape(())))
        elif v.shape == (shape[0],) and shape[1] == 1:
            v = v.reshape(shape)
        if v.shape != shape or not np.all(np.isfinite(v)):
            raise ValueError(message)
        return v

    def parameter_vector(self, overrides: Mapping[str, Any] | Iterable[tuple[Any, Any]] | None = None) -> np.ndarray:
        """The user parameters' values as one vector (the layout of :attr:`user_parameters`):
        :meth:`set_value`'s, replaced by ``overrides`` (parameter or name -> value)."""
        values = dict(self._values)
        items = overrides.items() if isinstance(overrides, Mapping) else (overrides or ())
        for key, value in items:
            name = self._parameter_name(key)
            values[name] = self._parameter_value(name, value)
        missing = [name for name, _ in self._parameters if name not in values]
        if missing:
            raise ValueError(f"parameter(s) {', '.join(map(repr, missing))} have no value: "
                             f"call set_value or pass solve(parameters=...)")
        return np.concatenate([values[name].ravel(order="F") for name, _ in self._parameters] + [np.zeros(0)])

    # ------------------------------------------------------------------ initial guess
    def initial_values(self, overrides: Any = None) -> dict[str, np.ndarray]:
        """The initial values set by :meth:`set_initial`, replaced by ``overrides``: an
        :class:`~problems.samplers.InitialGuess` (or anything with a 4x4 ``palm_pose`` and ``q``,
        such as a :class:`~firmopt.grasp.Grasp`) or a mapping of variable names to values."""
        values = dict(self._initial)
        if overrides is not None:
            if hasattr(overrides, "palm_pose") and hasattr(overrides, "q"):  # an InitialGuess, a Grasp
                overrides = {**palm_pose_guess(overrides.palm_pose), "q": overrides.q}
            if not isinstance(overrides, Mapping):
                raise ValueError("initial_guess must be an InitialGuess or a mapping of "
                                 f"{', '.join(INITIAL_VARIABLES)} to values")
            for key, value in overrides.items():
                name = self._variable_name(key)
                values[name] = self._initial_value(name, value)
        return values

    def _variable_name(self, variable: Any) -> str:
        symbols = {name: getattr(self, name) for name in INITIAL_VARIABLES}
        if isinstance(variable, str) and variable in symbols:
            return variable
        for name, sym in symbols.items():
            if isinstance(variable, ca.SX) and variable.shape == sym.shape and ca.is_equal(variable, sym):
                return name
        raise ValueError(f"an initial value can be set for {', '.join(INITIAL_VARIABLES)} (the lifted "
                         f"variables follow from them), got {variable!r}")

    def _initial_value(self, name: str, value: Any) -> np.ndarray:
        size = getattr(self, name).shape[0]
        try:
            v = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            v = np.zeros(0)
        if v.shape != (size,) or not np.all(np.isfinite(v)):
            raise ValueError(f"the initial value of {name} must be {size} finite numbers, got {value!r}")
        if name == "palm_quaternion" and not np.linalg.norm(v) > 1e-9:
            raise ValueError("the initial value of palm_quaternion must be a non-zero quaternion (w, x, y, z)")
        if name == "q":
            self.hand.check_limits(v, name="the initial value of q")
        return v

    def set_initial(self, variable: Any, value: Any = None) -> None:
        """Set where the first attempt of every following solve starts, as ``Opti.set_initial``.

        ``variable`` is ``palm_position``, ``palm_quaternion`` or ``q`` (the symbol or its name),
        or a mapping of them to values (e.g. :func:`palm_pose_guess` of a 4x4 palm pose). The
        sampler fills what is not set and draws every later attempt."""
        pairs = variable.items() if isinstance(variable, Mapping) else [(variable, value)]
        for key, v in pairs:
            name = self._variable_name(key)
            self._initial[name] = self._initial_value(name, v)
