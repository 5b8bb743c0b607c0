"""What a synthesis solve returns: the result, the attempt log, the accepted answer, the grasp record.

:class:`SynthesisResult` carries the accepted :class:`~firmopt.grasp.Grasp` with its certificate
and checks, one :class:`AttemptRecord` per attempt and the accepted NLP iterate
(:meth:`SynthesisResult.value` evaluates any expression of the problem's symbols there, as
``Opti``'s ``sol.value``); :meth:`SynthesisResult.debug` lists the user constraints that were
active or violated where rejected attempts ended.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from firmopt.certificate import Certificate
from firmopt.grasp import Grasp
from firmopt.wrench import ContactSet

from .checks import FeasibilityReport
from .ipopt import NLPResult
from .program import as_sx, free_symbols

if TYPE_CHECKING:
    from .synthesis import GraspSynthesis

__all__ = ["SynthesisResult", "AttemptRecord", "ConstraintValues", "RowFinding", "DebugReport", "Answer",
           "grasp_record", "STATUSES", "DEBUG_TOL"]

#: Statuses of a solve: ``"converged"`` (an accepted grasp), ``"infeasible"`` (every attempt
#: failed its checks), ``"budget_exhausted"`` (the time limit stopped the attempts), ``"error"``
#: (the programs could not be built). The statuses of single Ipopt runs are
#: :data:`problems.ipopt.NLP_STATUSES`.
STATUSES = ("converged", "infeasible", "budget_exhausted", "error")

#: Default distance (in the row's units) within which :meth:`SynthesisResult.debug` calls a row
#: active, and beyond which it calls it violated.
DEBUG_TOL = 1e-6


@dataclass(frozen=True)
class ConstraintValues:
    """A user constraint's rows at the last iterate of an attempt (``index``: the order added)."""

    index: int
    label: str
    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def violation(self) -> float:
        """The largest distance of a row beyond its bounds (0 when every row holds)."""
        return float(np.max(np.maximum(self.lower - self.values, self.values - self.upper), initial=0.0))


@dataclass(frozen=True)
class RowFinding:
    """One user constraint row that is active (within ``tol`` of a bound) or violated (beyond it)."""

    attempt: int
    constraint: int
    row: int
    label: str
    value: float
    lower: float
    upper: float
    state: str

    def __str__(self) -> str:
        return (f"attempt {self.attempt}: constraint {self.constraint} row {self.row} {self.state}: "
                f"{self.lower:.6g} <= {self.value:.6g} <= {self.upper:.6g}  [{self.label}]")


@dataclass(frozen=True)
class DebugReport:
    """The user constraint rows active or violated where the rejected attempts ended."""

    findings: tuple[RowFinding, ...]
    tol: float

    def __str__(self) -> str:
        if not self.findings:
            return f"no user constraint active or violated (tol {self.tol:g}) at a rejected attempt"
        return "\n".join(str(f) for f in self.findings)

    def violated(self) -> tuple[RowFinding, ...]:
        return tuple(f for f in self.findings if f.state == "violated")

    def active(self) -> tuple[RowFinding, ...]:
        return tuple(f for f in self.findings if f.state == "active")


def _findings(attempt: int, c: ConstraintValues, tol: float) -> list[RowFinding]:
    out = []
    for row, (v, lo, up) in enumerate(zip(c.values, c.lower, c.upper)):
        if v < lo - tol or v > up + tol:
            state = "violated"
        elif abs(v - lo) <= tol or abs(v - up) <= tol:
            state = "active"
        else:
            continue
        out.append(RowFinding(attempt, c.index, row, c.label, float(v), float(lo), float(up), state))
    return out


@dataclass(frozen=True)
class AttemptRecord:
    """One initial condition and what became of it (``rounds``: re-solves with Coal-linearized
    collision rows; ``wall_time``: its Ipopt solves; ``user_rows``: the user's constraints at the
    attempt's last iterate)."""

    attempt: int
    nlp_status: str
    iterations: int
    wall_time: float
    accepted: bool
    failed_checks: tuple[str, ...] = ()
    rounds: int = 0
    user_rows: tuple[ConstraintValues, ...] = field(default=(), repr=False, compare=False)


@dataclass(frozen=True)
class Answer:
    """The accepted NLP iterate with the symbols it gives values to (its program's decision vector
    and readable parameters)."""

    phase: str
    x_symbols: ca.SX
    x: np.ndarray
    p_symbols: ca.SX
    p: np.ndarray

    def value(self, expr: Any) -> float | np.ndarray:
        """``expr`` at the answer: a float for a scalar, a 1-D array for a column, else 2-D."""
        e = as_sx(expr, "the expression")
        foreign = free_symbols(e, self.x_symbols, self.p_symbols)
        if foreign:
            raise ValueError(
                f"the expression uses symbols without a value at the answer of the {self.phase!r} phase: {foreign} "
                f"(only the problem's variables and parameters have values"
                f"{'; the L1 polish has no slack' if self.phase == 'l1' else ''})")
        out = np.asarray(ca.Function("value", [self.x_symbols, self.p_symbols], [e])(self.x, self.p), dtype=float)
        if out.size == 1 and e.numel() == 1:
            return float(out.reshape(()))
        return out.ravel() if out.shape[1] == 1 else out


@dataclass(frozen=True)
class SynthesisResult:
    """Outcome of :meth:`GraspSynthesis.solve`.

    Attributes
    ----------
    status : str
        One of :data:`STATUSES`.
    grasp : Grasp or None
        The accepted grasp (contacts and inward normals in the object frame, q, palm pose).
    certificate : Certificate or None
        Its certificate under the problem's prior and beta (computed post hoc at the true contacts).
    checks : FeasibilityReport or None
        The independent feasibility check of the accepted grasp.
    attempts : int
    iterations : int
        Ipopt iterations over all attempts.
    wall_time : float
        Seconds over all attempts (sampling, Ipopt, checks, the certificate), without the one-off
        compilation of the programs (``build_time``).
    log : tuple of AttemptRecord
    seed : int
    message : str
    build_time : float
        Seconds this call spent compiling (0 once the problem is built, see :meth:`GraspSynthesis.build`).
    certify_time : float
        Seconds of ``wall_time`` spent in the certificate.
    answer : Answer or None
        The accepted NLP iterate (see :meth:`value`).
    """

    status: str
    grasp: Grasp | None
    certificate: Certificate | None
    checks: FeasibilityReport | None
    attempts: int
    iterations: int
    wall_time: float
    log: tuple[AttemptRecord, ...]
    seed: int
    message: str = ""
    build_time: float = 0.0
    certify_time: float = 0.0
    answer: Answer | None = field(default=None, repr=False, compare=False)

    @property
    def success(self) -> bool:
        return self.status == "converged"

    def value(self, expr: Any) -> float | np.ndarray:
        """Evaluate an expression of the problem's symbols (variables, parameters, the lifted
        symbols, ``tips``, ``contact_points``, ``normals``, ``W``, user parameters) at the accepted
        NLP iterate, as ``Opti``'s ``sol.value``. The grasp record's ``q`` is that iterate's ``q``
        clipped to the joint limits, its contacts those of the independent check.

        Raises
        ------
        ValueError
            Without an accepted answer, or for an expression with symbols of another problem.
        """
        if self.answer is None:
            raise ValueError(f"no accepted answer to evaluate at (status {self.status!r}: {self.message})")
        return self.answer.value(expr)

    def debug(self, tol: float = DEBUG_TOL) -> DebugReport:
        """The user constraint rows active (within ``tol`` of a bound) or violated (beyond it) at
        the last iterate of every rejected attempt, by attempt and in the order the constraints
        were added."""
        from firmopt.validation import check_nonnegative

        tol = check_nonnegative(tol, "tol")
        found = [f for rec in self.log if not rec.accepted for c in rec.user_rows
                 for f in _findings(rec.attempt, c, tol)]
        return DebugReport(tuple(found), tol)


def grasp_record(problem: GraspSynthesis, palm_pose: np.ndarray, q: np.ndarray, seed: int, attempt: int,
                 nlp: NLPResult, report: FeasibilityReport) -> Grasp:
    """The :class:`~firmopt.grasp.Grasp` of an attempt: the check's contacts, q, the palm pose and
    the provenance (objective, friction, prior, beta, seed, attempt, Ipopt's verdict)."""
    contacts = ContactSet(report.contact_points, report.contact_normals)
    return Grasp(
        contacts,
        hand=problem.hand.name,
        q=q,
        palm_pose=palm_pose,
        object=problem.obj.id,
        contact_names=problem.hand.fingertip_names,
        provenance={
            "source": "firmopt.problems.GraspSynthesis",
            "objective": problem.objective,
            "mu_objective": problem.mu_objective,
            "prior": problem.prior.to_dict(),
            "beta": problem.beta,
            "seed": seed,
            "attempt": attempt,
            "nlp_status": nlp.status,
            "iterations": nlp.iterations,
            "nlp_objective": float(nlp.f),
            "l_target": problem.l_target,
        },
        meta={"stand_in": bool(getattr(problem.obj, "stand_in", False))},
        id=problem.grasp_id(seed),
    )
