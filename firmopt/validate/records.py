"""Trial records: what one validation trial did and found, as plain data (JSONL-ready).

Outcomes
--------
``"held"``      lift: the raise held (the pull stages then grade it); shake: all directions held.
``"partial"``   shake and hand_shake only: some directions held, not all.
``"dropped"``   the object left the tolerance (or fewer than ``min_pads`` pads touched it).
``"no_grip"``   fewer than ``min_pads`` pads touched the object once the grip closed.
``"invalid"``   the grasp cannot be tested as given (``reason`` says why: fewer than two contacts,
                a contact off the object, a scene MuJoCo cannot compile); nothing was simulated.

A sweep may record a ``"dropped"`` outcome it did not simulate: ``inferred`` is then true and
``reason`` names the higher friction at which the same grasp dropped under the same protocol
(see :func:`firmopt.validate.sweep`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

__all__ = ["PhaseResult", "TrialRecord", "OUTCOMES", "SCHEMA"]

SCHEMA = "firmopt.trial/1"
OUTCOMES = ("held", "partial", "dropped", "no_grip", "invalid")


@dataclass(frozen=True)
class PhaseResult:
    """One graded phase of a trial: the raise, one pull stage, or one shake direction.

    ``slip`` (m) and ``rotation`` (degrees) are the largest object motions relative to the hand
    seen during the phase (since the grip closed); ``min_pads`` the fewest pads (or hand links) in
    contact at the checks; ``held`` / ``held_strict`` the standard and strict verdicts.
    """

    name: str
    held: bool
    held_strict: bool
    slip: float
    rotation: float
    min_pads: int
    duration: float


@dataclass(frozen=True)
class TrialRecord:
    """Result of one trial of one grasp at one friction coefficient.

    Attributes
    ----------
    protocol : str
        ``"lift"``, ``"shake"``, ``"hand_lift"`` or ``"hand_shake"``.
    grasp_id, object_id : str
    mu : float
        Coulomb friction coefficient of the trial.
    outcome : str
        One of :data:`OUTCOMES`.
    success, success_strict : bool
        Standard (3 cm / 30 deg) and strict (2 mm / 2 deg) verdicts: the raise held (lift), every
        direction held (shake).
    pull_held, pull_held_strict : float or None
        Lift: highest pull multiple of the weight held (0.0 if the raise held but no stage did;
        ``None`` if the raise failed).
    directions_held, directions_held_strict : int or None
        Shake: number of directions that retained the object.
    phases : list of PhaseResult
        Every graded phase in order (a trial stops at the first phase that drops the object).
    contacts : dict
        Contact statistics at the end of the grip and of the last phase (pads in contact, normal
        forces N, peak friction use ``|f_t| / (mu f_n)``, deepest penetration m).
    grip : dict
        Pad forces (N) and the internal-force solution they came from.
    settings : dict
        Physics and protocol settings used.
    reason : str
        Why a trial is invalid, has no grip or was inferred ('' otherwise).
    sim_time, wall_time : float
        Simulated and elapsed seconds.
    inferred : bool
        The outcome was not simulated but follows from a drop at a higher friction (no phases,
        no contact statistics).
    """

    protocol: str
    grasp_id: str
    object_id: str
    mu: float
    outcome: str
    success: bool = False
    success_strict: bool = False
    pull_held: float | None = None
    pull_held_strict: float | None = None
    directions_held: int | None = None
    directions_held_strict: int | None = None
    phases: tuple[PhaseResult, ...] = ()
    contacts: dict = field(default_factory=dict)
    grip: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    reason: str = ""
    sim_time: float = 0.0
    wall_time: float = 0.0
    inferred: bool = False

    def __post_init__(self):
        if self.outcome not in OUTCOMES:
            raise ValueError(f"outcome must be one of {OUTCOMES}, got {self.outcome!r}")
        object.__setattr__(self, "phases", tuple(self.phases))

    @property
    def key(self) -> tuple[str, str, float]:
        """``(grasp_id, protocol, mu)``: what a resumable sweep skips when already recorded."""
        return (self.grasp_id, self.protocol, round(float(self.mu), 12))

    def to_dict(self) -> dict:
        d = asdict(self)
        d["schema"] = SCHEMA
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "TrialRecord":
        if d.get("schema", SCHEMA) != SCHEMA:
            raise ValueError(f"unsupported trial record schema {d.get('schema')!r}; expected {SCHEMA!r}")
        kw = {k: v for k, v in d.items() if k != "schema"}
        kw["phases"] = tuple(PhaseResult(**p) for p in kw.get("phases", ()))
        return cls(**kw)

    def inferred_at(self, mu: float) -> "TrialRecord":
        """The record a lower friction ``mu`` gets without simulating, from this drop.

        A grasp that drops at some friction drops at every lower one under the same protocol:
        friction only shrinks the forces the contacts can carry (tested on the analytic cases).
        """
        if self.outcome != "dropped" or self.inferred:
            raise ValueError(f"only a simulated drop implies lower frictions, not {self.summary()!r}")
        if not mu < self.mu:
            raise ValueError(f"mu must be below the drop's mu = {self.mu:g}, got {mu!r}")
        return replace(self, mu=float(mu), phases=(), contacts={}, sim_time=0.0, wall_time=0.0, inferred=True,
                       reason=f"inferred: dropped at mu={self.mu:g}, so at any lower friction")

    def summary(self) -> str:
        """One line for humans."""
        graded = ""
        if self.pull_held is not None:
            graded = f", pull held x{self.pull_held:g}"
        elif self.directions_held is not None:
            graded = f", {self.directions_held}/{len(self.phases)} directions"
        why = f" ({self.reason})" if self.reason else ""
        return f"{self.protocol} {self.grasp_id} mu={self.mu:g}: {self.outcome}{graded}{why}"
