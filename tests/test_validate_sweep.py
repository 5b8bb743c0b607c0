"""Sweeps (order, resume, parallel = serial, inferred drops), the ``firmopt validate`` command."""

from __future__ import annotations

import csv
import json

import pytest

import firmopt.validate as fv
from _validate_cases import BALL, BOX, HALF, pinch, ring
from firmopt.grasp import Grasp, save_grasps
from firmopt.cli import main as firmopt_main
from firmopt.records import to_jsonable
from firmopt.wrench import ContactSet

FAST_LIFT = fv.LiftProtocol(pull_multiples=(1.0, 3.0), pull_hold=0.3, raise_time=0.5, dwell=0.1)
FAST_SHAKE = fv.ShakeProtocol(hold=0.2, directions=("+x", "+y"))
MUS = (0.3, 0.7)


def pool() -> list[Grasp]:
    offset = ContactSet([[HALF, 0, 0.01], [-HALF, 0, 0.01]], [[-1, 0, 0], [1, 0, 0]])
    single = ContactSet([[HALF, 0, 0]], [[-1, 0, 0]])
    return [Grasp(pinch(), object="cube", id="pinch"), Grasp(offset, object="cube", id="offset"),
            Grasp(single, object="cube", id="single")]


def run_sweep(**kw):
    return fv.sweep(pool(), BOX, MUS, lift_protocol=FAST_LIFT, shake_protocol=FAST_SHAKE, progress=False, **kw)


def test_sweep_runs_every_trial_in_order_and_matches_single_trials():
    records = run_sweep()
    assert [(r.grasp_id, r.protocol, r.mu) for r in records] == [
        (g, p, m) for g in ("pinch", "offset", "single") for p in ("lift", "shake") for m in MUS
    ]
    direct = fv.lift(pool()[0], BOX, 0.3, protocol=FAST_LIFT)
    assert records[0].outcome == direct.outcome and records[0].phases == direct.phases  # deterministic
    assert all(r.outcome == "invalid" for r in records if r.grasp_id == "single")
    assert {r.outcome for r in records if r.grasp_id == "pinch" and r.protocol == "lift"} == {"held"}


def test_sweep_resumes_without_rerunning_and_survives_a_torn_line(tmp_path):
    out = tmp_path / "trials.jsonl"
    first = run_sweep(out=out)
    lines = out.read_text().splitlines()
    assert len(lines) == len(first) == 12
    again = run_sweep(out=out)
    assert out.read_text().splitlines() == lines  # nothing re-ran
    assert [r.to_dict() for r in again] == [r.to_dict() for r in first]
    # a kill while writing the last record: drop it, leave half a line
    out.write_text("\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2])
    resumed = run_sweep(out=out)
    assert len(resumed) == 12 and resumed[-1].key == first[-1].key
    with pytest.raises(ValueError, match="exists"):
        run_sweep(out=out, resume=False)
    with pytest.raises(ValueError, match="other protocol or physics settings"):
        fv.sweep(pool(), BOX, MUS, out=out, lift_protocol=FAST_LIFT, shake_protocol=fv.ShakeProtocol(), progress=False)


def test_two_workers_give_the_same_records_as_one():
    serial = run_sweep(workers=1)
    parallel = run_sweep(workers=2)
    strip = lambda rs: [{k: v for k, v in r.to_dict().items() if k != "wall_time"} for r in rs]  # noqa: E731
    assert strip(parallel) == strip(serial)


def test_sweep_bad_input():
    no_object = [Grasp(pinch(), id="x")]
    with pytest.raises(ValueError, match="has no object id"):
        fv.sweep(no_object, progress=False)
    with pytest.raises(ValueError, match="not in objects"):
        fv.sweep(pool(), {"sphere": BOX}, progress=False)
    with pytest.raises(ValueError, match="protocols"):
        fv.sweep(pool(), BOX, protocols=("walk",), progress=False)
    with pytest.raises(ValueError, match="mu must be"):
        fv.sweep(pool(), BOX, mus=(0.0,), progress=False)
    with pytest.raises(ValueError, match="unique"):
        fv.sweep(pool() + pool()[:1], BOX, progress=False)


def test_objects_resolve_from_the_record_ids():
    records = fv.sweep(pool()[:1], None, (0.7,), ("lift",), lift_protocol=FAST_LIFT, progress=False)
    assert records[0].object_id == "cube" and records[0].outcome == "held"


# -- CLI ------------------------------------------------------------------------------------------------
def main(argv: list[str]) -> int:
    return firmopt_main(["validate", *argv])


def test_cli_writes_records_and_tables(tmp_path, capsys):
    pool_file = save_grasps(tmp_path / "pool.jsonl", pool()[:2])
    out = tmp_path / "res"
    assert main([str(pool_file), "--mus", "0.3,0.7", "--protocol", "lift", "--out", str(out), "--quiet"]) == 0
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [(r["protocol"], float(r["mu"])) for r in rows] == [("lift", 0.3), ("lift", 0.7)]
    assert all(int(r["trials"]) == 2 and int(r["invalid"]) == 0 for r in rows)
    trials = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert len(trials) == 4 and all(t["schema"] == "firmopt.trial/1" for t in trials)
    assert (out / "summary.md").read_text().startswith("**firmopt validate pool.jsonl: 2 grasps, 4 trials, 0 inferred")
    assert len(list(csv.DictReader((out / "trials.csv").open()))) == 4


def test_cli_restart_and_a_second_writer_wait_for_the_run_writing_the_file(tmp_path, capsys):
    from firmopt.runs.lock import holding

    pool_file = save_grasps(tmp_path / "pool.jsonl", pool()[:1])
    out = tmp_path / "res"
    argv = [str(pool_file), "--mus", "0.7", "--protocol", "lift", "--out", str(out), "--quiet"]
    assert main(argv) == 0
    before = (out / "trials.jsonl").read_text()
    with holding(out / "trials.jsonl"):  # another run is writing the file
        for extra in ([], ["--restart"]):
            assert main(argv + extra) == 1
            assert "is being written by another run" in capsys.readouterr().err
    assert (out / "trials.jsonl").read_text() == before  # --restart did not delete it under the other run
    assert main(argv + ["--restart"]) == 0 and (out / "trials.jsonl").read_text().count("\n") == 1


@pytest.mark.parametrize(
    "argv, message",
    [
        (["missing.jsonl"], "grasp file not found"),
        (["{pool}", "--mus", "0,0.5"], "mu must be a finite number in (0, 10000], got 0.0"),
        (["{pool}", "--mus", "-1"], "mu must be a finite number in (0, 10000], got -1.0"),
        (["{pool}", "--object", "teapot"], "unknown object id 'teapot'"),
    ],
)
def test_cli_errors_are_one_line(tmp_path, capsys, argv, message):
    pool_file = save_grasps(tmp_path / "pool.jsonl", pool()[:1])
    argv = [a.replace("{pool}", str(pool_file)) for a in argv]
    assert main(argv + ["--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("firmopt validate: error:") and message in err[0]


def test_cli_rejects_unknown_protocol_names(tmp_path):
    with pytest.raises(SystemExit):
        main([str(tmp_path / "p.jsonl"), "--protocol", "spin"])


# -- early exit across frictions --------------------------------------------------------------------------
RAISE = fv.LiftProtocol(pull_multiples=(), raise_time=0.5, dwell=0.1)
IN_PLANE = fv.ShakeProtocol(accel=1.5 * 9.81, hold=0.2, directions=("+z", "-z"))  # the pinch needs mu > 0.3
LADDER = (0.1, 0.2, 0.4, 0.6, 0.9)


def analytic_pool() -> list[Grasp]:
    """The closed-form cases (needed mu over the raise, grip 5): pinch 0.26, rings at the equator 0.26,
    25 deg above 0.75, 25 deg below ~0.33; none within 25 % of a friction of LADDER."""
    return [Grasp(pinch(), object=BOX.id, id="pinch"), Grasp(ring(0.0), object=BALL.id, id="equator"),
            Grasp(ring(25.0), object=BALL.id, id="above"), Grasp(ring(-25.0), object=BALL.id, id="below")]


def analytic_sweep(**kw):
    return fv.sweep(analytic_pool(), {BOX.id: BOX, BALL.id: BALL}, LADDER, lift_protocol=RAISE,
                    shake_protocol=IN_PLANE, progress=False, **kw)


def _outcome(r):
    return (r.key, r.outcome, r.success, r.success_strict, r.pull_held, r.directions_held, r.directions_held_strict)


def test_inferred_drops_agree_with_simulating_every_friction():
    inferred = analytic_sweep(infer_lower=True)
    simulated = analytic_sweep(infer_lower=False)
    assert [_outcome(r) for r in inferred] == [_outcome(r) for r in simulated]
    assert not any(r.inferred for r in simulated)
    guessed = [r for r in inferred if r.inferred]
    assert {r.protocol for r in guessed} == {"lift", "shake"}
    assert {r.grasp_id for r in guessed if r.protocol == "lift"} == {"pinch", "equator", "above", "below"}
    assert len(guessed) >= 8
    for r in guessed:  # never simulated, and backed by a simulated drop at a higher friction
        assert r.outcome == "dropped" and r.phases == () and r.sim_time == 0.0 and "inferred: dropped at mu=" in r.reason
        assert any(s.grasp_id == r.grasp_id and s.protocol == r.protocol and s.mu > r.mu and s.outcome == "dropped"
                   and not s.inferred for s in inferred)
    # the grades the closed forms predict: the ring above the equator needs 0.75, the others ~0.26-0.33
    held = {(r.grasp_id, r.mu) for r in simulated if r.protocol == "lift" and r.success}
    assert held == {(g, m) for g in ("pinch", "equator", "below") for m in (0.4, 0.6, 0.9)} | {("above", 0.9)}


def test_resume_without_inference_simulates_the_inferred_trials(tmp_path):
    out = tmp_path / "trials.jsonl"
    grasps = analytic_pool()[:1]
    first = fv.sweep(grasps, BOX, LADDER, ("lift",), out=out, lift_protocol=RAISE, progress=False)
    n_inferred = sum(r.inferred for r in first)
    assert n_inferred == 1  # the pinch drops at 0.2, so 0.1 is inferred
    lines = len(out.read_text().splitlines())
    again = fv.sweep(grasps, BOX, LADDER, ("lift",), out=out, lift_protocol=RAISE, infer_lower=False, progress=False)
    assert len(out.read_text().splitlines()) == lines + n_inferred and not any(r.inferred for r in again)
    assert [_outcome(r) for r in again] == [_outcome(r) for r in first]
    # the simulated record now supersedes the inferred one, also when resumed with inference on
    later = fv.sweep(grasps, BOX, LADDER, ("lift",), out=out, lift_protocol=RAISE, progress=False)
    assert not any(r.inferred for r in later) and len(out.read_text().splitlines()) == lines + n_inferred


def test_a_resumed_drop_settles_lower_frictions_added_later(tmp_path):
    out = tmp_path / "trials.jsonl"
    grasps = analytic_pool()[:1]
    fv.sweep(grasps, BOX, (0.2, 0.6), ("lift",), out=out, lift_protocol=RAISE, progress=False)
    more = fv.sweep(grasps, BOX, (0.1, 0.2, 0.6), ("lift",), out=out, lift_protocol=RAISE, progress=False)
    assert [(r.mu, r.outcome, r.inferred) for r in more] == [(0.1, "dropped", True), (0.2, "dropped", False),
                                                              (0.6, "held", False)]


def test_only_a_simulated_drop_implies_lower_frictions():
    held = fv.lift(pinch(), BOX, 0.6, protocol=RAISE)
    dropped = fv.lift(pinch(), BOX, 0.2, protocol=RAISE)
    with pytest.raises(ValueError, match="only a simulated drop"):
        held.inferred_at(0.1)
    with pytest.raises(ValueError, match="below the drop's mu"):
        dropped.inferred_at(0.3)
    guess = dropped.inferred_at(0.1)
    with pytest.raises(ValueError, match="only a simulated drop"):
        guess.inferred_at(0.05)
    back = fv.TrialRecord.from_dict(json.loads(json.dumps(to_jsonable(guess.to_dict()))))
    assert back.inferred and back.mu == 0.1 and back.grip == to_jsonable(dropped.grip)


def test_cli_counts_inferred_outcomes_and_no_infer_simulates_them(tmp_path):
    pool_file = save_grasps(tmp_path / "pool.jsonl", pool()[:1])
    args = [str(pool_file), "--mus", "0.1,0.3,0.7", "--protocol", "lift", "--grip", "2", "--quiet"]
    assert main(args + ["--out", str(tmp_path / "a")]) == 0  # grip 2: the pinch needs mu > 0.55
    rows = {float(r["mu"]): r for r in csv.DictReader((tmp_path / "a" / "summary.csv").open())}
    assert {m: int(r["inferred"]) for m, r in rows.items()} == {0.1: 1, 0.3: 0, 0.7: 0}
    assert "1 inferred" in (tmp_path / "a" / "summary.md").read_text().splitlines()[0]
    trials = list(csv.DictReader((tmp_path / "a" / "trials.csv").open()))
    assert [(float(t["mu"]), t["outcome"], t["inferred"]) for t in trials] == [
        (0.1, "dropped", "True"), (0.3, "dropped", "False"), (0.7, "held", "False")]
    assert main(args + ["--out", str(tmp_path / "b"), "--no-infer"]) == 0
    rows = list(csv.DictReader((tmp_path / "b" / "summary.csv").open()))
    assert [int(r["inferred"]) for r in rows] == [0, 0, 0] and float(rows[0]["success"]) == 0.0
