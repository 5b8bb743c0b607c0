"""Grasp records (JSON / JSONL / NPZ round trips, schema versions, bad records) and the durable
record helpers (atomic writes, append-only JSONL with a torn tail, tables)."""

from __future__ import annotations

import importlib.util
import json
import math
import os

import numpy as np
import pytest

from firmopt.examples import example, example_grasps
from firmopt.grasp import SCHEMA, Grasp, GraspFormatError, load_grasps, save_grasps
from firmopt.records import (
    append_jsonl,
    atomic_write_text,
    csv_table,
    from_json_float,
    markdown_table,
    read_jsonl,
    to_jsonable,
    write_table,
)
from firmopt.wrench import ContactSet


def full_grasp() -> Grasp:
    """A grasp with every optional field filled in."""
    cs = ContactSet([[0.03, 0.0, 0.01], [-0.03, 0.005, 0.0], [0.0, 0.03, -0.01]],
                    [[-1.0, 0.0, 0.0], [1.0, 0.1, 0.0], [0.0, -1.0, 0.2]], center=[0.001, -0.002, 0.003],
                    tangents=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    pose = np.eye(4)
    pose[:3, 3] = [0.1, 0.0, -0.05]
    return Grasp(cs, hand="allegro", q=np.linspace(-0.2, 1.3, 16), palm_pose=pose, object="ycb:006_mustard_bottle",
                 contact_names=["index", "middle", "thumb"], provenance={"synthesizer": "firmopt", "seed": 3},
                 meta={"flags": ["a"], "score": 0.5})


def assert_same_grasp(a: Grasp, b: Grasp) -> None:
    """Same record, contacts to round-off (see test_round_trip_is_bit_exact)."""
    assert a.id == b.id
    for f in ("points", "normals", "center", "tx", "ty"):
        np.testing.assert_allclose(getattr(a.contacts, f), getattr(b.contacts, f), rtol=0, atol=1e-15)
    for f in ("q", "palm_pose"):
        x, y = getattr(a, f), getattr(b, f)
        assert (x is None and y is None) or np.array_equal(x, y)
    assert (a.hand, a.object, a.contact_names, a.provenance, a.meta) == (b.hand, b.object, b.contact_names,
                                                                          b.provenance, b.meta)


GRASPS = [full_grasp()] + example_grasps()


@pytest.mark.parametrize("g", GRASPS, ids=lambda g: g.id)
def test_json_round_trip(g):
    text = g.to_json()
    assert json.loads(text)["schema"] == SCHEMA == "firmopt.grasp/2"
    assert_same_grasp(Grasp.from_json(text), g)


@pytest.mark.parametrize("suffix", [".jsonl", ".json", ".npz", ".txt"])
def test_file_round_trip(tmp_path, suffix):
    path = tmp_path / f"pool{suffix}"
    assert save_grasps(path, GRASPS) == path
    back = load_grasps(path)
    assert len(back) == len(GRASPS)
    for a, b in zip(back, GRASPS):
        assert_same_grasp(a, b)


def test_single_grasp_npz_and_json_object(tmp_path):
    g = full_grasp()
    assert_same_grasp(Grasp.from_npz(g.to_npz(tmp_path / "one.npz")), g)
    (tmp_path / "one.json").write_text(g.to_json())
    assert_same_grasp(load_grasps(tmp_path / "one.json")[0], g)
    (tmp_path / "wrapped.json").write_text(json.dumps({"grasps": [g.to_dict()]}))
    assert_same_grasp(load_grasps(tmp_path / "wrapped.json")[0], g)
    save_grasps(tmp_path / "two.npz", [g, g])
    with pytest.raises(GraspFormatError, match="expected one grasp"):
        Grasp.from_npz(tmp_path / "two.npz")


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_round_trip_is_bit_exact(tmp_path, suffix):
    g = full_grasp()
    save_grasps(tmp_path / f"g{suffix}", [g])
    back = load_grasps(tmp_path / f"g{suffix}")[0]
    assert back.contacts == g.contacts
    assert back.with_contacts(back.contacts).id == g.with_contacts(g.contacts).id


def test_grasps_compare_equal():
    g = full_grasp()
    assert Grasp.from_json(g.to_json()) == g


def test_minimal_record_and_content_id():
    d = {"schema": SCHEMA, "contacts": {"points": [[0, 0, 0.03]], "normals": [[0, 0, -1]]}}
    a, b = Grasp.from_dict(d), Grasp.from_dict(dict(d))
    assert a.id == b.id and len(a.id) == 16 and a.hand is None and a.q is None
    assert Grasp.from_dict({**d, "hand": "leap"}).id != a.id  # the id hashes the content
    assert Grasp.from_dict({**d, "id": "mine"}).id == "mine"
    assert a.with_contacts(example("cube_five").contacts).id != a.id
    assert a.with_contacts(example("cube_five").contacts, id="x").id == "x"
    # a record without a schema key is read as the current schema
    assert Grasp.from_dict({"contacts": d["contacts"]}).id == a.id


def test_jsonl_append(tmp_path):
    path = tmp_path / "pool.jsonl"
    save_grasps(path, GRASPS[:2])
    save_grasps(path, GRASPS[2:4], append=True)
    assert [g.id for g in load_grasps(path)] == [g.id for g in GRASPS[:4]]
    with pytest.raises(ValueError, match="append=True needs a .jsonl"):
        save_grasps(tmp_path / "pool.json", GRASPS, append=True)


def test_torn_last_jsonl_line_is_tolerated(tmp_path):
    path = tmp_path / "pool.jsonl"
    save_grasps(path, GRASPS[:3])
    with open(path, "a") as fh:
        fh.write(GRASPS[3].to_json()[:40])  # a write interrupted by a kill: no newline
    assert [g.id for g in load_grasps(path)] == [g.id for g in GRASPS[:3]]


def test_malformed_last_line_with_newline_is_an_error(tmp_path):
    path = tmp_path / "pool.jsonl"
    save_grasps(path, GRASPS[:2])
    with open(path, "a") as fh:
        fh.write("{oops\n")  # complete but malformed: not a torn write
    with pytest.raises(ValueError, match=r"pool\.jsonl: line 3"):
        load_grasps(path)


def test_malformed_middle_line_is_a_grasp_format_error(tmp_path):
    path = tmp_path / "pool.jsonl"
    path.write_text(GRASPS[0].to_json() + "\n{not json\n" + GRASPS[1].to_json() + "\n")
    with pytest.raises(GraspFormatError, match=r"pool\.jsonl"):
        load_grasps(path)


@pytest.mark.parametrize("record, match", [
    ({"schema": SCHEMA, "contacts": {"points": [[0, 0, "nan"]], "normals": [[0, 0, 1]]}}, "points must be finite"),
    ({"schema": SCHEMA, "contacts": {"points": [[0, 0, 0]], "normals": [[0, 0, 0]]}}, "normals must be non-zero"),
    ({"schema": SCHEMA, "contacts": {"points": [[0, 0, 0]]}}, "invalid grasp record"),
    ({"schema": SCHEMA}, "no 'contacts'"),
    ({"schema": "firmopt.grasp/9", "contacts": {}}, "unsupported schema version 'firmopt.grasp/9'"),
    ({"schema": "dexgraspnet/1", "contacts": {}}, "unknown record schema"),
    ({"schema": SCHEMA, "contacts": {"points": [[0, 0, 0]], "normals": [[0, 0, 1]]}, "palm_pose": [[1, 0], [0, 1]]},
     "palm_pose must have shape"),
    ({"schema": SCHEMA, "contacts": {"points": [[0, 0, 0]], "normals": [[0, 0, 1]]}, "q": [0.1, float("inf")]},
     "q must be finite"),
    ({"schema": SCHEMA, "contacts": {"points": [[0, 0, 0]], "normals": [[0, 0, 1]]}, "contact_names": ["a", "b"]},
     "contact_names must name all 1"),
    ([1, 2], "must be a JSON object"),
])
def test_bad_records_name_the_file_and_index(tmp_path, record, match):
    path = tmp_path / "pool.jsonl"
    path.write_text(GRASPS[0].to_json() + "\n" + GRASPS[1].to_json() + "\n" + json.dumps(record) + "\n")
    with pytest.raises(GraspFormatError, match=match) as err:
        load_grasps(path)
    assert str(err.value).startswith(f"{path}: record 2: ") and str(err.value).endswith("(line 3 of the file)")
    assert isinstance(err.value, ValueError)


def test_bad_records_in_a_json_list_and_npz(tmp_path):
    path = tmp_path / "pool.json"
    path.write_text(json.dumps([GRASPS[0].to_dict(), {"schema": SCHEMA}]))
    with pytest.raises(GraspFormatError, match=r"pool\.json: record 1: grasp record has no 'contacts'"):
        load_grasps(path)
    (tmp_path / "n.json").write_text("3")
    with pytest.raises(GraspFormatError, match="expected a grasp record or a list"):
        load_grasps(tmp_path / "n.json")
    np.savez(tmp_path / "other.npz", schema=np.array("someone/1"), count=np.array(0))
    with pytest.raises(GraspFormatError, match="not a firmopt grasp NPZ"):
        load_grasps(tmp_path / "other.npz")
    with pytest.raises(GraspFormatError, match="not valid JSON"):
        Grasp.from_json("{")


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="grasp file not found"):
        load_grasps(tmp_path / "nope.jsonl")


def test_grasp_validation():
    cs = example("cube_five").contacts
    with pytest.raises(ValueError, match="contacts must be a ContactSet"):
        Grasp(np.zeros((3, 3)))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="palm_pose must have shape"):
        Grasp(cs, palm_pose=np.eye(3))
    with pytest.raises(ValueError, match="contact_names"):
        Grasp(cs, contact_names=["a"])
    g = Grasp(cs, q=[0.1, 0.2])
    with pytest.raises(ValueError):
        g.q[0] = 1.0  # read-only


def test_parquet_needs_pyarrow_or_round_trips(tmp_path):
    path = tmp_path / "pool.parquet"
    if importlib.util.find_spec("pyarrow") is None:
        with pytest.raises(ValueError, match="pyarrow"):
            save_grasps(path, GRASPS)
        path.write_bytes(b"PAR1")
        with pytest.raises(GraspFormatError, match="pyarrow"):
            load_grasps(path)
    else:
        save_grasps(path, GRASPS)
        for a, b in zip(load_grasps(path), GRASPS):
            assert_same_grasp(a, b)


# -- records helpers ---------------------------------------------------------------------------

def test_atomic_write_leaves_no_temporary_files(tmp_path):
    target = tmp_path / "sub" / "table.md"
    atomic_write_text(target, "one")
    atomic_write_text(target, "two")
    assert target.read_text() == "two"
    assert sorted(os.listdir(target.parent)) == ["table.md"]


def test_append_and_read_jsonl(tmp_path):
    path = tmp_path / "log.jsonl"
    append_jsonl(path, {"a": 1, "x": np.float64(math.inf)})
    append_jsonl(path, [{"a": 2}, {"a": 3, "v": np.arange(2)}])
    rows = list(read_jsonl(path))
    assert rows == [{"a": 1, "x": "inf"}, {"a": 2}, {"a": 3, "v": [0, 1]}]
    with open(path, "a") as fh:
        fh.write('{"a": 4')
    assert len(list(read_jsonl(path))) == 3
    with pytest.raises(ValueError, match="line 4"):
        list(read_jsonl(path, tolerate_torn_tail=False))


def test_append_after_a_torn_line_starts_a_new_line(tmp_path):
    path = tmp_path / "log.jsonl"
    append_jsonl(path, [{"a": 1}, {"a": 2}])
    with open(path, "a") as fh:
        fh.write('{"a": 3, "b"')  # killed mid-write
    append_jsonl(path, {"a": 4})
    assert list(read_jsonl(path)) == [{"a": 1}, {"a": 2}, {"a": 4}]


def test_to_jsonable_and_back():
    value = {"x": np.array([1.0, np.inf, -np.inf, np.nan]), "n": np.int64(3), "b": (np.bool_(True),), 1: "k"}
    out = to_jsonable(value)
    assert out == {"x": [1.0, "inf", "-inf", "nan"], "n": 3, "b": [True], "1": "k"}
    json.dumps(out, allow_nan=False)  # strict JSON
    assert [from_json_float(v) for v in out["x"][:3]] == [1.0, math.inf, -math.inf]
    assert math.isnan(from_json_float("nan")) and math.isnan(from_json_float(None))


def test_tables(tmp_path):
    rows = [{"name": "a", "v": 1.23456789, "inf": math.inf, "ok": True, "none": None},
            {"name": "b", "v": -2e-12, "inf": -math.inf, "ok": False, "none": None}]
    md = markdown_table(rows)
    assert md.splitlines()[0] == "| name | v | inf | ok | none |"
    assert md.splitlines()[2] == "| a | 1.235 | inf | yes |  |"
    assert md.splitlines()[3] == "| b | -2e-12 | -inf | no |  |"
    csv = csv_table(rows, ["name", "v", "inf"])
    assert csv.splitlines() == ["name,v,inf", "a,1.23456789,inf", "b,-2e-12,-inf"]  # full precision
    md_path, csv_path = write_table(tmp_path / "t", rows, title="T")
    assert md_path.read_text().startswith("**T**\n\n| name |")
    assert csv_path.read_text().splitlines()[1].startswith("a,1.23456789,")
    assert markdown_table([], ["a", "b"]) == "| a | b |\n|---|---|\n"


def test_atomic_writes_get_the_mode_open_would_give(tmp_path):
    """A written file is readable as the umask allows (a shared HTML view, a table), not private 0600."""
    import os
    import stat

    from firmopt.records import atomic_write_text

    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
        plain = tmp_path / "b.txt"
        plain.write_text("x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == stat.S_IMODE(plain.stat().st_mode) == 0o644
