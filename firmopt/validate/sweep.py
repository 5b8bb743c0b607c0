"""Friction sweeps: every grasp x friction x protocol, process-parallel, resumable, with a progress bar.

Each grasp is one unit of work (its grip forces are solved once and reused for every trial);
records are appended to a JSONL file as each grasp finishes, so an interrupted sweep restarts where
it stopped (``resume=True`` skips every ``(grasp_id, protocol, mu)`` already in the file; one sweep
writes a file at a time, :class:`firmopt.runs.RunLog`). Each trial stops as soon as its outcome is
known (the object left the tolerance).

Early exit across frictions (``infer_lower=True``): a grasp's frictions run from the highest down,
and once a pad protocol (``lift``, ``shake``) drops the object at some mu, every lower mu of that
protocol is recorded as dropped without simulating (``TrialRecord.inferred``; the drop is
monotone in mu: friction only shrinks the forces the contacts can carry, and the analytic cases
agree run both ways). ``hand_lift`` and ``hand_shake`` are always simulated: the servos' squeeze
and the links' contacts are not friction-exact, so one drop says nothing certain about a lower
friction.
"""

from __future__ import annotations

import os
from typing import Any, Iterable, Mapping, Sequence

from ..grasp import Grasp
from ..records import to_jsonable
from ..runs import Executor, Progress, RunLog, WorkerSetup, execute, fingerprint, make_executor
from ..grip import internal_grip
from .hand_lift import hand_lift
from .hand_shake import HAND_SHAKE, hand_shake
from .pads import check_trial_mu, lift, shake
from .physics import DEFAULT_PHYSICS, Physics
from .protocol import LiftProtocol, ShakeProtocol
from .records import TrialRecord
from .scene import SimObject, sim_object

__all__ = ["sweep", "PROTOCOLS", "DEFAULT_PROTOCOLS", "INFERABLE", "resolve_objects", "DEFAULT_MUS"]

DEFAULT_MUS = (0.2, 0.3, 0.4, 0.7)
PROTOCOLS = ("lift", "shake", "hand_lift", "hand_shake")
DEFAULT_PROTOCOLS = ("lift", "shake")
INFERABLE = ("lift", "shake")  # protocols whose drop implies a drop at every lower friction


def resolve_objects(grasps: Sequence[Grasp], objects: Any = None) -> dict[str, SimObject]:
    """Simulation objects by grasp id.

    ``objects`` is one object for every grasp, a mapping from object id to object, or ``None`` to
    rebuild each grasp's ``object`` id with :func:`firmopt.objects.from_id`.
    """
    out: dict[str, SimObject] = {}
    cache: dict[str, SimObject] = {}
    single = None if objects is None or isinstance(objects, Mapping) else sim_object(objects)
    for g in grasps:
        if single is not None:
            out[g.id] = single
            continue
        if not g.object:
            raise ValueError(f"grasp {g.id!r} has no object id; pass objects= (an object or a mapping id -> object)")
        if g.object not in cache:
            if isinstance(objects, Mapping):
                if g.object not in objects:
                    raise ValueError(f"grasp {g.id!r} names object {g.object!r}, which is not in objects= {sorted(objects)}")
                cache[g.object] = sim_object(objects[g.object])
            else:
                from ..objects import from_id

                cache[g.object] = sim_object(from_id(g.object))
        out[g.id] = cache[g.object]
    return out


def _context(objects: dict[str, SimObject], lift_protocol, shake_protocol, physics, infer_lower: bool) -> dict[str, Any]:
    return {"objects": objects, "lift": lift_protocol, "shake": shake_protocol, "physics": physics,
            "infer_lower": infer_lower, "hands": {}}


def _hand(ctx: dict[str, Any], name: str | None):
    """The hand model for a full-hand lift, loaded once per sweep context (``None`` if unnamed)."""
    if name is None:
        return None
    if name not in ctx["hands"]:
        from .. import robots

        ctx["hands"][name] = robots.load(name)
    return ctx["hands"][name]


def _drop_above(drops: list[TrialRecord], protocol: str, mu: float) -> TrialRecord | None:
    """The simulated drop under ``protocol`` at the lowest friction above ``mu`` (None if there is none)."""
    return min((d for d in drops if d.protocol == protocol and d.mu > mu), key=lambda d: d.mu, default=None)


def _run_grasp(ctx: dict[str, Any], unit: tuple[dict, list[tuple[str, float]], list[dict]]) -> list[dict]:
    """Work unit: all pending trials ``(grasp, todo, drops)`` of one grasp, highest friction first; the
    grip forces are solved once for all (the sweep context ``ctx`` is built once per process).

    ``drops`` are the grasp's simulated drops already recorded (a resumed sweep); with
    ``ctx["infer_lower"]`` they and every new drop under a protocol of :data:`INFERABLE` settle
    the lower frictions of that protocol without simulating.
    """
    grasp_dict, todo, drops = unit
    grasp = Grasp.from_dict(grasp_dict)
    obj, physics = ctx["objects"][grasp.id], ctx["physics"]
    known = [TrialRecord.from_dict(d) for d in drops]
    grip = None
    records = []
    for name, mu in sorted(todo, key=lambda t: (PROTOCOLS.index(t[0]), -t[1])):
        source = _drop_above(known, name, mu) if ctx["infer_lower"] and name in INFERABLE else None
        if source is not None:
            records.append(source.inferred_at(mu).to_dict())
            continue
        if name == "hand_lift":
            r = hand_lift(grasp, obj, mu, hand=_hand(ctx, grasp.hand), protocol=ctx["lift"], physics=physics)
        elif name == "hand_shake":
            r = hand_shake(grasp, obj, mu, hand=_hand(ctx, grasp.hand), physics=physics)
        else:
            if grip is None and grasp.contacts.n >= 2:
                grip = internal_grip(grasp.contacts)
            run, protocol = (lift, ctx["lift"]) if name == "lift" else (shake, ctx["shake"])
            r = run(grasp, obj, mu, protocol=protocol, physics=physics, grip=grip)
        if r.outcome == "dropped":
            known.append(r)
        records.append(r.to_dict())
    return records


def _stamp(settings: Mapping) -> str:
    """Fingerprint of the protocol and physics settings a trial record carries (``TrialRecord.settings``)."""
    return fingerprint({"protocol": settings.get("protocol"), "physics": settings.get("physics")})


def sweep(
    grasps: Iterable[Grasp],
    objects: Any = None,
    mus: Sequence[float] = DEFAULT_MUS,
    protocols: Sequence[str] = DEFAULT_PROTOCOLS,
    *,
    out: str | os.PathLike | None = None,
    resume: bool = True,
    workers: int = 1,
    executor: str | Executor = "local",
    lift_protocol: LiftProtocol | None = None,
    shake_protocol: ShakeProtocol | None = None,
    physics: Physics | None = None,
    infer_lower: bool = True,
    progress: bool = True,
) -> list[TrialRecord]:
    """Run every grasp at every friction under every protocol.

    Parameters
    ----------
    grasps : iterable of Grasp
    objects : object, mapping or None
        See :func:`resolve_objects`.
    mus : sequence of float
        Friction coefficients (> 0).
    protocols : sequence of {"lift", "shake", "hand_lift", "hand_shake"}
        ``hand_lift`` and ``hand_shake`` (:data:`firmopt.validate.hand_shake.HAND_SHAKE`, the
        benchmark protocol) need grasps with ``hand``, ``q`` and ``palm_pose`` (else an invalid
        record); they execute the grasps' targets (computed when a record has none).
    out : path, optional
        JSONL file the trial records are appended to (and resumed from).
    resume : bool
        Skip trials already recorded in ``out``; with ``False`` an existing file is an error.
    workers : int
        Worker processes (1: run in this process), or Ray tasks in flight (0: no limit).
    executor : {"local", "ray"} or Executor
        Where the grasps run (:func:`firmopt.runs.make_executor`).
    lift_protocol, shake_protocol, physics : optional
        Settings (defaults: the paper's protocols and :data:`DEFAULT_PHYSICS`); ``hand_lift`` uses
        ``lift_protocol``.
    infer_lower : bool
        Record the frictions below a drop of ``lift`` or ``shake`` as dropped without simulating
        them (``inferred=True``; see the module docstring). With ``False`` every trial is simulated,
        and a resumed sweep re-runs the inferred trials of its file.
    progress : bool
        Show a tqdm progress bar over trials.

    Returns
    -------
    list of TrialRecord
        One per (grasp, protocol, mu), in input order, including those resumed from ``out``.
    """
    grasps = list(grasps)
    for g in grasps:
        if not isinstance(g, Grasp):
            raise ValueError(f"grasps must be firmopt.Grasp records, got {type(g).__name__}")
    ids = [g.id for g in grasps]
    if len(set(ids)) != len(ids):
        raise ValueError("grasp ids must be unique within a sweep (records are keyed by grasp id)")
    mus = tuple(check_trial_mu(m) for m in mus)
    protocols = tuple(protocols)
    bad = [p for p in protocols if p not in PROTOCOLS]
    if bad or not protocols or not mus:
        raise ValueError(f"protocols must be a non-empty subset of {PROTOCOLS} and mus non-empty; got {protocols}, {mus}")
    runner = make_executor(executor, workers)
    objs = resolve_objects(grasps, objects)
    settings = (lift_protocol or LiftProtocol(), shake_protocol or ShakeProtocol(), physics or DEFAULT_PHYSICS)
    infer_lower = bool(infer_lower)

    if out is not None and os.path.exists(out) and not resume:
        raise ValueError(f"{out} exists; pass resume=True to continue it or choose another file")
    lift_now, shake_now, physics_now = (to_jsonable(x.to_dict()) for x in settings)
    expected = {name: _stamp({"protocol": p, "physics": physics_now})
                for name, p in (("lift", lift_now), ("hand_lift", lift_now), ("shake", shake_now),
                                ("hand_shake", to_jsonable(HAND_SHAKE.to_dict())))}
    log = RunLog(out, key=lambda d: (d["grasp_id"], d["protocol"], round(float(d["mu"]), 12)),
                 settings=lambda d: expected[d["protocol"]], stamp=lambda d: _stamp(d["settings"]),
                 # with infer_lower=False an inferred trial is run again; its new line supersedes
                 finished=lambda d: infer_lower or not d["inferred"],
                 mismatch="trials run with other protocol or physics settings")
    with log:
        drops: dict[str, list[dict]] = {}
        for r in map(TrialRecord.from_dict, log.records()):
            if r.outcome == "dropped" and not r.inferred and r.protocol in INFERABLE:
                drops.setdefault(r.grasp_id, []).append(r.to_dict())
        plan = []
        for g in grasps:
            todo = [(p, m) for p in protocols for m in mus if (g.id, p, round(m, 12)) not in log]
            if todo:
                plan.append((g.to_dict(), todo, drops.get(g.id, [])))
        total = sum(len(t) for _, t, _ in plan)
        execute(_run_grasp, plan, log, executor=runner, setup=WorkerSetup(_context, (objs, *settings, infer_lower)),
                progress=Progress(desc="validate", unit="trial", total=total, enabled=progress and total > 0))
    return [TrialRecord.from_dict(log.get((g.id, p, round(m, 12)))) for g in grasps for p in protocols for m in mus]
