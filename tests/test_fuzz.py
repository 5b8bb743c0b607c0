"""Bad input through the public API and the CLI, as a careful new user would try it (issue 14).

Every case must end in one of two ways, within a time budget:

- a ``ValueError`` / ``FileNotFoundError`` (or a subclass) raised by *our* code (the innermost frame
  of the traceback is in the project, not in numpy, scipy, trimesh or a back end) whose message
  contains the expected words (the parameter or file and what is allowed); or
- a value that is finite, or comes with a status saying why it is not (``eps_result``, certificates).

The CLI cases run ``firmopt`` in-process (exit 1 with one ``firmopt <command>: error: ...`` line, or
argparse's exit 2 naming the option), and a few as real processes with a wall-clock timeout. A
case that runs past its budget is a hang and fails. The whole module is meant to stay under two
minutes.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import signal
import subprocess
import sys
import traceback
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import firmopt
import firmopt.objects as objects
from firmopt import friction as F
from firmopt import prior_specs as PS
from firmopt import metrics as M
from firmopt.certificate import certify
from firmopt.cli import main
from firmopt.examples import example_grasps
from firmopt.grasp import load_grasps
from firmopt.inscribed import signed_radius
from firmopt.programs import simplex_distance
from firmopt.problems import GraspSynthesis, synthesize_pool
from firmopt.solvers import available_solvers
from firmopt.wrench import ContactSet

#: Folders whose code may raise the error a user sees (the project's own source).
ROOT = Path(firmopt.__file__).resolve().parents[1]
OURS = tuple(str(ROOT / d) + os.sep for d in ("firmopt", "problems", "solvers", "robots", "studies"))
#: Wall-clock budget of one case (s): far above any case's normal run, far below a hang.
BUDGET = 30

NAN, INF = float("nan"), float("inf")
CS = example_grasps()[0].contacts
GRASP = example_grasps()[0]


class Hang(Exception):
    pass


@contextlib.contextmanager
def budget(seconds: int = BUDGET):
    """Raise :class:`Hang` if the block runs longer than ``seconds`` (SIGALRM, main thread)."""
    def alarm(signum, frame):
        raise Hang(f"no answer within {seconds} s")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _raised_by_us(exc: BaseException) -> bool:
    frames = traceback.extract_tb(exc.__traceback__)
    return bool(frames) and frames[-1].filename.startswith(OURS)


def check_refused(call, words: str) -> None:
    """``call()`` raises a named ValueError / FileNotFoundError from our code, in time."""
    try:
        with budget():
            value = call()
    except Hang as exc:
        pytest.fail(f"hang: {exc}")
    except (ValueError, FileNotFoundError) as exc:
        assert _raised_by_us(exc), "deep error: raised inside a library:\n" + "".join(traceback.format_exception(exc))
        assert words.lower() in str(exc).lower(), f"message does not name the problem ({words!r}): {exc}"
        return
    except Exception as exc:  # noqa: BLE001 - any other type is a defect of the error handling
        pytest.fail("deep error: " + "".join(traceback.format_exception(exc)))
    pytest.fail(f"silently accepted: returned {value!r}")


def check_answered(call, documented: tuple = ()) -> None:
    """``call()`` returns a finite value, one with a status, or one of the ``documented`` values
    (``l_star = -inf`` outside the affine hull, ``mu_star = inf`` never force-closed), in time."""
    try:
        with budget():
            value = call()
    except Hang as exc:
        pytest.fail(f"hang: {exc}")
    status = getattr(value, "status", None)
    numbers = [getattr(value, "value", value)] if not isinstance(value, (list, tuple)) else list(value)
    finite = all(isinstance(v, (int, float)) and (math.isfinite(v) or v in documented) for v in numbers)
    assert finite or status is not None, f"non-finite result without a status: {value!r}"


# ---------------------------------------------------------------------------------- API cases
def _sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    p = np.random.default_rng(n).normal(size=(n, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    return 0.05 * p, -p


W = CS.basis(8).W(0.7)
BIG_W = np.tile(W, (1, 70))  # 2240 primitive wrenches
MIXTURE = json.dumps(F.ADVERSE.to_dict())

API_REFUSED = {
    # metrics: numeric options (finite, sign, range), names
    "eps tol=-1": (lambda: M.eps(CS, 0.7, tol=-1), "tol must be a finite number > 0"),
    "eps tol=nan": (lambda: M.eps(CS, 0.7, tol=NAN), "tol must be"),
    "eps tol=inf": (lambda: M.eps(CS, 0.7, tol=INF), "tol must be"),
    "eps tol=0": (lambda: M.eps(CS, 0.7, tol=0.0), "tol must be"),
    "eps tol='1e-9'": (lambda: M.eps(CS, 0.7, tol="1e-9"), "tol must be"),
    "eps mu=-1": (lambda: M.eps(CS, -1.0), "mu must be a finite number in [0, 10000]"),
    "eps mu=nan": (lambda: M.eps(CS, NAN), "mu must be"),
    "eps mu=inf": (lambda: M.eps(CS, INF), "mu must be"),
    "eps mu=1e200": (lambda: M.eps(CS, 1e200), "mu must be a finite number in [0, 10000]"),
    "eps mu='0.5'": (lambda: M.eps(CS, "0.5"), "mu must be"),
    "eps mu=None": (lambda: M.eps(CS, None), "mu must be"),
    "eps n_edges=2": (lambda: M.eps(CS, 0.7, n_edges=2), "n_edges must be an integer in [3, 64]"),
    "eps n_edges=100000": (lambda: M.eps(CS, 0.7, n_edges=100000), "n_edges must be an integer in [3, 64]"),
    "eps n_edges=3.5": (lambda: M.eps(CS, 0.7, n_edges=3.5), "n_edges must be"),
    "eps n_edges='8'": (lambda: M.eps(CS, 0.7, n_edges="8"), "n_edges must be"),
    "eps normalization": (lambda: M.eps(CS, 0.7, normalization="unit"), "normalization must be one of"),
    "eps torque_scale=0": (lambda: M.eps(CS, 0.7, torque_scale=0.0), "torque_scale must be"),
    "eps torque_scale=-1": (lambda: M.eps(CS, 0.7, torque_scale=-1.0), "torque_scale must be"),
    "eps torque_scale=1e300": (lambda: M.eps(CS, 0.7, torque_scale=1e300), "torque_scale must be a finite number in (0, 1000]"),
    "eps torque_scale=nan": (lambda: M.eps(CS, 0.7, torque_scale=NAN), "torque_scale must be"),
    "eps method": (lambda: M.eps(CS, 0.7, method="cdd"), "method must be one of"),
    "eps qp_solver": (lambda: M.eps(CS, 0.7, qp_solver="gurobi"), "installed back ends: " + ", ".join(available_solvers)),
    "eps lp_solver": (lambda: M.eps(CS, 0.7, lp_solver="glpk"), "'glpk' is not available"),
    "eps on_uncertain": (lambda: M.eps(CS, 0.7, on_uncertain="loud"), "on_uncertain must be one of"),
    "eps contacts=None": (lambda: M.eps(None, 0.7), "contacts must be a ContactSet"),
    "eps contacts=list": (lambda: M.eps([[0, 0, 0]], 0.7), "contacts must be a ContactSet"),
    "eps_curve mu=-1": (lambda: M.eps_curve(CS, [0.5, -1.0]), "mu must be"),
    "eps_beta prior": (lambda: M.eps_beta(CS, "slippery"), "cannot parse prior 'slippery'"),
    "eps_beta prior dict": (lambda: M.eps_beta(CS, {"type": "normal"}), "missing the field 'mean'"),
    "eps_beta prior number": (lambda: M.eps_beta(CS, 0.7), "a prior must be a Prior, a dict or a string"),
    "eps_beta beta=0": (lambda: M.eps_beta(CS, "adverse", beta=0.0), "beta must be a finite number in (0, 1)"),
    "eps_beta beta=1": (lambda: M.eps_beta(CS, "adverse", beta=1.0), "beta must be"),
    "eps_beta beta=nan": (lambda: M.eps_beta(CS, "adverse", beta=NAN), "beta must be"),
    "eps_beta beta='0.9'": (lambda: M.eps_beta(CS, "adverse", beta="0.9"), "beta must be"),
    "q_beta method": (lambda: M.q_beta(CS, "adverse", method="quad"), "method must be one of"),
    "q_beta n_samples=0": (lambda: M.q_beta(CS, "adverse", method="mc", n_samples=0), "n_samples must be"),
    "q_beta n_samples=1e12": (lambda: M.q_beta(CS, "adverse", method="mc", n_samples=10**12), "n_samples must be an integer in [1, 100000000]"),
    "q_beta prior": (lambda: M.q_beta(CS, "uniform:0.5"), "cannot parse prior"),
    "l_star mu=nan": (lambda: M.l_star(CS, NAN), "mu must be"),
    "l_star_beta prior": (lambda: M.l_star_beta(CS, '{"type": "point"}'), "missing the field 'value'"),
    "mu_star xtol=-1": (lambda: M.mu_star(CS, xtol=-1.0), "xtol must be"),
    "mu_star xtol=nan": (lambda: M.mu_star(CS, xtol=NAN), "xtol must be"),
    "mu_star bracket=str": (lambda: M.mu_star(CS, bracket=("a", "b")), "bracket[0] must be"),
    "mu_star bracket=3": (lambda: M.mu_star(CS, bracket=(0.1, 0.2, 0.3)), "bracket must be a pair"),
    "beta_c prior": (lambda: M.beta_c(CS, "gauss:1,2"), "cannot parse prior 'gauss:1,2'"),
    "signed_radius W shape": (lambda: signed_radius(np.ones((5, 4))), "W must have shape (6, m)"),
    "signed_radius W nan": (lambda: signed_radius(np.full((6, 4), NAN)), "W must be finite"),
    "signed_radius W 1e300": (lambda: signed_radius(W * 1e300), "W must have entries of magnitude <= W_LIMIT"),
    "signed_radius many generators": (lambda: signed_radius(BIG_W), "at most MAX_GENERATORS = 320"),
    "eps of 100 contacts": (lambda: M.eps(ContactSet(*_sphere(100)), 0.5), "W has 800 primitive wrenches"),
    "certify 3000 contacts": (lambda: certify(ContactSet(*_sphere(3000)), "adverse"), "W has 24000 primitive wrenches"),
    "certify sign-only 3000 contacts": (lambda: certify(ContactSet(*_sphere(3000)), "adverse", radii=False),
                                        "W has 24000 primitive wrenches"),
    "certify prior": (lambda: certify(CS, "slippery"), "cannot parse prior"),
    "certify beta": (lambda: certify(CS, "adverse", beta=1.5), "beta must be"),
    "certify mu_nom": (lambda: certify(CS, "adverse", mu_nom=1e300), "mu_nom must be a finite number in [0, 10000]"),
    "certify tol": (lambda: certify(CS, "adverse", tol=-1.0, q_beta_method=None), "tol must be"),
    "certify q_beta_method": (lambda: certify(CS, "adverse", q_beta_method="mcmc"), "q_beta_method must be one of"),
    "certify qp_solver": (lambda: certify(CS, "adverse", qp_solver="mosek"), "installed back ends"),
    "certify n_edges": (lambda: certify(CS, "adverse", n_edges=10**5), "n_edges must be an integer in [3, 64]"),
    # contact sets
    "ContactSet 1e300 point": (lambda: ContactSet([[1e300, 0, 0]], [[1, 0, 0]]), "points must lie within 1000 m"),
    "ContactSet 1e150 point": (lambda: certify(ContactSet(CS.points * 1e150, CS.normals), "nominal"), "points must lie within"),
    "ContactSet nan point": (lambda: ContactSet([[NAN, 0, 0]], [[1, 0, 0]]), "points must be finite"),
    "ContactSet inf normal": (lambda: ContactSet([[0, 0, 0]], [[INF, 0, 0]]), "normals must be finite"),
    "ContactSet zero normal": (lambda: ContactSet([[0, 0, 0]], [[0, 0, 0]]), "normals must be non-zero"),
    "ContactSet shape": (lambda: ContactSet([[0, 0]], [[0, 1]]), "points must have shape (n, 3)"),
    "ContactSet text": (lambda: ContactSet([["a", 0, 0]], [[0, 0, 1]]), "points must be an array"),
    "ContactSet empty": (lambda: ContactSet(np.zeros((0, 3)), np.zeros((0, 3))), "at least one contact"),
    "ContactSet center far": (lambda: ContactSet([[0, 0, 0]], [[0, 0, 1]], center=[1e9, 0, 0]), "center must be"),
    "ContactSet tangents": (lambda: ContactSet([[0, 0, 0]], [[0, 0, 1]], tangents=[[0, 0, 1]]), "tangents must not be parallel"),
    # priors
    "Normal mean=-1": (lambda: F.Normal(-1.0, 0.1), "mean must be"),
    "Normal std=1e300": (lambda: F.Normal(0.7, 1e300), "std must be a finite number in [0, 10000]"),
    "Normal std=0": (lambda: F.Normal(0.7, 0.0), "std must be > 0"),
    "Uniform reversed": (lambda: F.Uniform(0.5, 0.2), "high must be > low"),
    "Uniform huge": (lambda: F.Uniform(0.0, 1e300), "high must be"),
    "PointMass nan": (lambda: F.PointMass(NAN), "value must be"),
    "Empirical empty": (lambda: F.Empirical([]), "samples must contain"),
    "Empirical huge": (lambda: F.Empirical([0.5, 1e300]), "samples must be finite and in [0, 10000]"),
    "Mixture weights": (lambda: F.Mixture([(0.5, F.NOMINAL), (0.4, F.ADVERSE)]), "sum to 1"),
    "Mixture component": (lambda: F.Mixture([(1.0, "nominal")]), "must be a Prior"),
    "sample n=-1": (lambda: F.NOMINAL.sample(-1), "n must be"),
    "sample n=1e12": (lambda: F.NOMINAL.sample(10**12), "n must be an integer in [0, 100000000]"),
    "cvar beta=2": (lambda: F.ADVERSE.cvar(2.0), "beta must be"),
    "ppf u=2": (lambda: F.ADVERSE.ppf(2.0), "u must lie in [0, 1]"),
    "parse_prior type missing field": (lambda: PS.parse_prior('{"type":"normal"}'), "missing the field 'mean'"),
    "parse_prior broken JSON": (lambda: PS.parse_prior('{"type": "normal", '), "is not valid JSON"),
    "parse_prior unknown type": (lambda: PS.parse_prior('{"type": "cauchy"}'), "unknown prior type 'cauchy'"),
    "parse_prior compact arity": (lambda: PS.parse_prior("normal:0.7"), "cannot parse prior 'normal:0.7'"),
    "parse_prior empty": (lambda: PS.parse_prior(""), "cannot parse prior"),
    "parse_prior None": (lambda: PS.parse_prior(None), "a prior must be"),
    "parse_priors empty": (lambda: PS.parse_priors(","), "must name at least one prior"),
    "parse_priors JSON cut": (lambda: PS.parse_priors("nominal," + MIXTURE[:-5]), "invalid JSON"),
    "prior_from_dict components": (lambda: PS.prior_from_dict({"type": "mixture", "components": 1}), "'components'"),
    "prior_from_dict scipy name": (lambda: PS.prior_from_dict({"type": "scipy", "name": "os"}), "'name'"),
    "prior_from_dict not a dict": (lambda: PS.prior_from_dict(["normal"]), "'type' key"),
    # objects
    "objects.get teapot": (lambda: objects.get("teapot"), "unknown object preset 'teapot'; available"),
    "Mesh.load missing": (lambda: objects.Mesh.load("missing.obj"), "mesh file not found: missing.obj"),
    "Mesh.load format": (lambda: objects.Mesh.load("model.xyz"), "unsupported mesh format '.xyz'"),
    "ycb without a root": (lambda: objects.ycb("mustard_bottle", root="/nonexistent/ycb"), "YCB directory not found"),
}

#: Cases that need files (built once in a temporary folder): name -> (file name, call, words).
FILE_CASES = {
    "load_grasps garbage npz": ("garbage.npz", load_grasps, "not a readable firmopt grasp NPZ"),
    "load_grasps foreign npz": ("foreign.npz", load_grasps, "not a firmopt grasp NPZ"),
    "load_grasps pickled npz": ("pickled.npz", load_grasps, "not a readable firmopt grasp NPZ"),
    "load_grasps random jsonl": ("random.jsonl", load_grasps, "random.jsonl: line 1 is not UTF-8 text"),
    "load_grasps random json": ("random.json", load_grasps, "random.json: not a text (UTF-8) grasp file"),
    "load_grasps number lines": ("numbers.jsonl", load_grasps, "numbers.jsonl: record 0"),
    "load_grasps bad line": ("badline.jsonl", load_grasps, "badline.jsonl: line 2 is not valid JSON"),
    "load_grasps bad record": ("badrecord.jsonl", load_grasps, "badrecord.jsonl: record 0"),
    "load_grasps missing": ("missing.jsonl", load_grasps, "grasp file not found"),
    "Mesh.load corrupt stl": ("corrupt.stl", objects.Mesh.load, "corrupt.stl"),
    "Mesh.load random obj": ("random.obj", objects.Mesh.load, "random.obj"),
}

#: Cases of synthesis (a problem is built before most checks: a few seconds each at most).
SYNTHESIS_REFUSED = {
    "GraspSynthesis qp_solver": (dict(qp_solver="gurobi"), "installed back ends: " + ", ".join(available_solvers)),
    "GraspSynthesis lp_solver": (dict(lp_solver="glpk"), "'glpk' is not available"),
    "GraspSynthesis d_min='2mm'": (dict(d_min="2mm"), "d_min must be a finite number >= 0 (m), got '2mm'"),
    "GraspSynthesis d_min=-1": (dict(d_min=-1.0), "d_min must be"),
    "GraspSynthesis table_height=nan": (dict(table_height=NAN), "table_height must be a finite number"),
    "GraspSynthesis accept_l_star=nan": (dict(accept_l_star=NAN), "accept_l_star must be"),
    "GraspSynthesis accept_l_star=2": (dict(accept_l_star=2.0), "accept_l_star must be a finite number in [0, 1]"),
    "GraspSynthesis l_target=0": (dict(l_target=0.0), "l_target must be"),
    "GraspSynthesis beta=1": (dict(beta=1.0), "beta must be"),
    "GraspSynthesis mu_nom=1e9": (dict(mu_nom=1e9), "mu_nom must be a finite number in [0, 10000]"),
    "GraspSynthesis n_edges": (dict(n_edges=100000), "n_edges must be an integer in [3, 64]"),
    "GraspSynthesis prior": (dict(prior="slippery"), "cannot parse prior"),
    "GraspSynthesis objective": (dict(objective="max_volume"), "objective must be one of"),
    "GraspSynthesis hand": (dict(hand="robotiq"), "robotiq"),
    "GraspSynthesis object": (dict(obj="teapot"), "unknown object preset 'teapot'"),
}

POOL_REFUSED = {
    "synthesize_pool n=-3": (dict(n=-3), "n (number of seeds) must be an integer in [1, 1000000], got -3"),
    "synthesize_pool n=0": (dict(n=0), "n (number of seeds) must be an integer in [1, 1000000]"),
    "synthesize_pool n=1e9": (dict(n=1e9), "n (number of seeds) must be an integer in [1, 1000000]"),
    "synthesize_pool n=2.5": (dict(n=2.5), "n (number of seeds) must be an integer"),
    "synthesize_pool seeds=[-1]": (dict(seeds=[-1]), "seeds must be an integer in [0, 4294967295], got -1"),
    "synthesize_pool seeds=['a']": (dict(seeds=["a"]), "seeds must be an integer"),
    "synthesize_pool seeds repeated": (dict(seeds=[1, 1]), "seeds must be distinct"),
    "synthesize_pool seeds=[]": (dict(seeds=[]), "seeds must name at least one seed"),
    "synthesize_pool huge range": (dict(seeds=range(10**9)), "at most MAX_SEEDS = 1000000"),
    "synthesize_pool max_attempts=0": (dict(max_attempts=0), "max_attempts must be an integer >= 1"),
    "synthesize_pool time_limit=nan": (dict(time_limit=NAN), "time_limit must be a finite number > 0"),
    "synthesize_pool executor": (dict(executor="slurm"), "executor must be one of"),
    "synthesize_pool d_min": (dict(d_min="2mm"), "d_min must be"),
}

#: Inputs that are odd but valid: the answer must be finite or carry a status.
API_ANSWERED = {
    "eps_beta prior as a string": lambda: M.eps_beta(CS, "adverse"),
    "eps_beta JSON mixture": lambda: M.eps_beta(CS, MIXTURE),
    "q_beta prior as a string": lambda: M.q_beta(CS, "nominal", method="mc", n_samples=200, rng=0),
    "beta_c prior as a string": lambda: M.beta_c(CS, "adverse"),
    "eps at the friction limit": lambda: M.eps_result(CS, 1e4),
    "eps at mu = 0": lambda: M.eps_result(CS, 0.0),
    "eps of one contact": lambda: M.eps_result(ContactSet([[0, 0, 0.03]], [[0, 0, -1]]), 0.7),
    "eps of coincident contacts": lambda: M.eps_result(ContactSet([[0, 0, 0.03]] * 4, [[0, 0, -1]] * 4), 0.7),
    "eps with huge normals": lambda: M.eps_result(ContactSet(CS.points, CS.normals * 1e200), 0.7),
    "eps far from the origin": lambda: M.eps_result(ContactSet(CS.points + 999.0, CS.normals, center=[999.0] * 3), 0.7),
    "eps 320 generators": lambda: signed_radius(np.tile(W, (1, 10))),
    "simplex_distance of W * 1e300": lambda: [simplex_distance(W * 1e300).distance / 1e300],
    "signed_radius of W * 1e-200": lambda: signed_radius(W * 1e-200),
    "eps at the limits of every range": lambda: M.eps_result(
        ContactSet(CS.points * (999.0 / np.abs(CS.points).max()), CS.normals), 1e4, torque_scale=1e3),
    "mu_star of one contact": (lambda: M.mu_star(ContactSet([[0, 0, 0.03]], [[0, 0, -1]])), (math.inf,)),
    "certify one contact": lambda: certify(ContactSet([[0, 0, 0.03]], [[0, 0, -1]]), "adverse", q_beta_method=None),
    "eps with 64 edges": lambda: M.eps_result(CS, 0.7, n_edges=64),
    "l_star of one contact": (lambda: M.l_star(ContactSet([[0, 0, 0.03]], [[0, 0, -1]]), 0.7), (-math.inf,)),
    "l_star of the example": lambda: M.l_star(CS, 0.7),
    "mu_star of the example": lambda: M.mu_star(CS),
    **{f"eps on {s}": (lambda s=s: M.eps_result(CS, 0.3, qp_solver=s)) for s in available_solvers},
    # the corners of the documented ranges, on every back end: an answer with a status, fast
    **{f"eps at the range corners on {s}": (lambda s=s: M.eps_result(
        ContactSet(CS.points * (999.0 / np.abs(CS.points).max()), CS.normals), 1e4, torque_scale=1e3, qp_solver=s))
       for s in available_solvers},
    **{f"eps of a lever-arm corner on {s}": (lambda s=s: M.eps_result(
        ContactSet(example_grasps()[4].contacts.points * 3e4, example_grasps()[4].contacts.normals), 0.5,
        torque_scale=1e3, qp_solver=s)) for s in available_solvers},
}


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("bad")
    rng = np.random.default_rng(14)
    noise = bytes(rng.integers(128, 256, 400, dtype=np.uint8))  # never valid UTF-8 at byte 0
    (d / "garbage.npz").write_bytes(noise)
    np.savez(d / "foreign.npz", x=np.arange(3))
    with zipfile.ZipFile(d / "pickled.npz", "w") as z:  # an object array: numpy wants allow_pickle
        buf = io.BytesIO()
        np.save(buf, np.array([{"a": 1}], dtype=object), allow_pickle=True)
        z.writestr("schema.npy", buf.getvalue())
    (d / "random.jsonl").write_bytes(noise + b"\n" + noise)
    (d / "random.json").write_bytes(noise)
    (d / "numbers.jsonl").write_text("3\n4\n")
    (d / "badline.jsonl").write_text(json.dumps(GRASP.to_dict()) + "\n{not json\n" + json.dumps(GRASP.to_dict()) + "\n")
    (d / "badrecord.jsonl").write_text('{"schema": "firmopt.grasp/1", "contacts": {"points": [[0, 0, 0]]}}\n')
    (d / "corrupt.stl").write_bytes(b"solid x\n" + noise)
    (d / "random.obj").write_bytes(noise)
    (d / "random_records.jsonl").write_bytes(noise + b"\n")
    (d / "garbage_tail.jsonl").write_bytes(noise.replace(b"\n", b""))
    from firmopt.grasp import save_grasps

    save_grasps(d / "pool.jsonl", example_grasps()[:2])
    return d


@pytest.mark.parametrize("name", sorted(API_REFUSED))
def test_api_refuses_bad_input_by_name(name):
    call, words = API_REFUSED[name]
    check_refused(call, words)


@pytest.mark.parametrize("name", sorted(FILE_CASES))
def test_api_refuses_bad_files_by_name(name, bad_files):
    file, call, words = FILE_CASES[name]
    check_refused(lambda: call(bad_files / file), words)


@pytest.mark.parametrize("name", sorted(SYNTHESIS_REFUSED))
def test_synthesis_refuses_bad_options_at_construction(name):
    kw, words = SYNTHESIS_REFUSED[name]
    kw = {"hand": "realhand_l6", "obj": "cube", **kw}
    check_refused(lambda: GraspSynthesis(kw.pop("hand"), kw.pop("obj"), **kw), words)


@pytest.mark.parametrize("name", sorted(POOL_REFUSED))
def test_pools_refuse_bad_seeds_and_budgets_up_front(name, tmp_path):
    kw, words = POOL_REFUSED[name]
    check_refused(lambda: synthesize_pool("realhand_l6", "cube", out=tmp_path / "pool.jsonl", progress=False, **kw),
                  words)
    assert not (tmp_path / "pool.jsonl").exists()  # refused before anything was written


def test_seed_out_of_range_is_refused_by_solve():
    problem = GraspSynthesis("realhand_l6", "cube")
    for seed, words in ((-1, "seed must be an integer in [0, 4294967295]"), (2**40, "seed must be"), ("0", "seed must be")):
        check_refused(lambda: problem.solve(seed=seed), words)
    check_refused(lambda: problem.solve(max_attempts=0), "max_attempts must be")
    check_refused(lambda: problem.solve(time_limit=-1.0), "time_limit must be")


@pytest.mark.parametrize("name", sorted(API_ANSWERED))
def test_odd_but_valid_input_gets_an_answer_or_a_status(name):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", M.UncertainValueWarning)
        case = API_ANSWERED[name]
        check_answered(*case) if isinstance(case, tuple) else check_answered(case)


FLOATS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e-300, 1e4, 1e300]),
                   st.integers(-10, 10**6), st.text(max_size=3), st.none())


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mu=FLOATS, beta=FLOATS, tol=FLOATS, n_edges=st.one_of(st.integers(-5, 200), FLOATS))
def test_certify_on_random_options_names_the_bad_one_or_answers(mu, beta, tol, n_edges):
    """Any mix of values for ``mu_nom``, ``beta``, ``tol`` and ``n_edges``: a named error from our
    code for the first bad one, or a certificate with a status."""
    kw = dict(mu_nom=mu, beta=beta, tol=tol, n_edges=n_edges, q_beta_method=None)
    try:
        with budget():
            cert = certify(CS, "adverse", **kw)
    except Hang as exc:
        pytest.fail(f"hang: {exc} ({kw})")
    except ValueError as exc:
        assert _raised_by_us(exc), "".join(traceback.format_exception(exc))
        assert any(name in str(exc) for name in ("mu_nom", "beta", "tol", "n_edges")), str(exc)
        return
    assert cert.status in ("ok", "uncertain")
    assert all(math.isfinite(v) or cert.status == "uncertain" for v in (cert.eps_nom, cert.eps_beta))


# ---------------------------------------------------------------------------------- CLI cases
CLI_CASES = {
    # certify
    "certify --beta 0": (["certify", "--beta", "0"], "beta must be a finite number in (0, 1)"),
    "certify --beta nan": (["certify", "--beta", "nan"], "beta must be"),
    "certify --beta x": (["certify", "--beta", "x"], "argument --beta: invalid float value: 'x'"),
    "certify --mu-nom 1e200": (["certify", "--mu-nom", "1e200"], "--mu-nom must be a finite number in [0, 10000]"),
    "certify --mu-nom -1": (["certify", "--mu-nom", "-1"], "--mu-nom must be"),
    "certify --n-edges 2": (["certify", "--n-edges", "2"], "n_edges must be an integer in [3, 64]"),
    "certify --n-edges 100000": (["certify", "--n-edges", "100000"], "n_edges must be an integer in [3, 64]"),
    "certify --prior slippery": (["certify", "--prior", "slippery"], "cannot parse prior 'slippery'"),
    "certify --prior ,": (["certify", "--prior", ","], "--prior must name at least one prior"),
    "certify --prior JSON missing field": (["certify", "--prior", '{"type": "normal"}'], "missing the field 'mean'"),
    "certify --prior JSON cut": (["certify", "--prior", "nominal," + MIXTURE[:-3]], "invalid JSON"),
    "certify --prior point:1e9": (["certify", "--prior", "point:1e9"], "value must be a finite number in [0, 10000]"),
    "certify --qp-solver": (["certify", "--qp-solver", "gurobi"], "installed back ends"),
    "certify --lp-solver": (["certify", "--lp-solver", "glpk"], "'glpk' is not available"),
    "certify --workers 0": (["certify", "--workers", "0"], "--workers must be >= 1"),
    "certify --method": (["certify", "--method", "cdd"], "argument --method: invalid choice"),
    "certify missing file": (["certify", "{d}/missing.jsonl"], "grasp file not found"),
    "certify garbage npz": (["certify", "{d}/garbage.npz"], "garbage.npz: not a readable firmopt grasp NPZ"),
    "certify random jsonl": (["certify", "{d}/random.jsonl"], "random.jsonl: line 1 is not UTF-8 text"),
    "certify random json": (["certify", "{d}/random.json"], "random.json: not a text (UTF-8) grasp file"),
    "certify number lines": (["certify", "{d}/numbers.jsonl"], "numbers.jsonl: record 0"),
    "certify --records number lines": (["certify", "--records", "{d}/numbers.jsonl"],
                                       "numbers.jsonl: line 1 must be a JSON object"),
    "certify bad line": (["certify", "{d}/badline.jsonl"], "badline.jsonl: line 2 is not valid JSON"),
    "certify --records random": (["certify", "--records", "{d}/random_records.jsonl"], "random_records.jsonl: line 1"),
    "certify --records garbage tail": (["certify", "--records", "{d}/garbage_tail.jsonl"],
                                       "garbage_tail.jsonl: line 1 is not a JSONL record"),
    # validate: options are checked before MuJoCo runs
    "validate random jsonl": (["validate", "{d}/random.jsonl"], "random.jsonl: line 1 is not UTF-8 text"),
    "validate missing": (["validate", "{d}/missing.jsonl"], "grasp file not found"),
    "validate --mus 1e300": (["validate", "{d}/pool.jsonl", "--mus", "1e300"], "mu must be a finite number in (0, 10000]"),
    "validate --mus nan": (["validate", "{d}/pool.jsonl", "--mus", "nan"], "mu must be"),
    "validate --mus a,b": (["validate", "{d}/pool.jsonl", "--mus", "a,b"], "expected comma-separated numbers"),
    "validate --grip -1": (["validate", "{d}/pool.jsonl", "--grip", "-1"], "grip must be a finite number > 0"),
    "validate --limit 0": (["validate", "{d}/pool.jsonl", "--limit", "0"], "--limit must be >= 1"),
    "validate --protocol": (["validate", "{d}/pool.jsonl", "--protocol", "shake2"], "protocols must be among"),
    "validate --object teapot": (["validate", "{d}/pool.jsonl", "--object", "teapot"], "unknown object id 'teapot'"),
    # import
    "import missing root": (["import", "dexgraspnet", "{d}/nowhere", "--out", "{d}/x.jsonl"], "DexGraspNet root not found"),
    "import --contact-tol": (["import", "dexgraspnet", "{d}", "--out", "{d}/x.jsonl", "--contact-tol", "-1"],
                             "contact_tol must be"),
    "import --max-per-object": (["import", "dexgraspnet", "{d}", "--out", "{d}/x.jsonl", "--max-per-object", "0"],
                                "max_per_object must be"),
    "hands unknown": (["hands", "robotiq"], "invalid choice: 'robotiq'"),
    "solvers bogus": (["solvers", "--bogus"], "unrecognized arguments: --bogus"),
    # synthesize: options are refused before any problem is built
    "synthesize -n 0": (["synthesize", "-n", "0"], "-n must be an integer in [1, 1000000], got 0"),
    "synthesize -n -3": (["synthesize", "-n", "-3"], "-n must be an integer in [1, 1000000]"),
    "synthesize -n 1e9": (["synthesize", "-n", "1e9"], "argument -n/--n: invalid int value: '1e9'"),
    "synthesize -n 1000000000": (["synthesize", "-n", "1000000000"], "-n must be an integer in [1, 1000000]"),
    "synthesize --seed -1": (["synthesize", "--seed", "-1"], "--seed must be an integer in [0,"),
    "synthesize --object teapot": (["synthesize", "--object", "teapot"], "--object 'teapot' is not a built-in object"),
    "synthesize --object missing.obj": (["synthesize", "--object", "{d}/missing.obj"], "--object: mesh file not found"),
    "synthesize --object corrupt.stl": (["synthesize", "--object", "{d}/corrupt.stl"], "corrupt.stl"),
    "synthesize --object random.obj": (["synthesize", "--object", "{d}/random.obj"], "random.obj"),
    "synthesize --prior": (["synthesize", "--prior", "slippery"], "cannot parse prior 'slippery'"),
    "synthesize --beta": (["synthesize", "--beta", "2"], "beta must be"),
    "synthesize --hand": (["synthesize", "--hand", "robotiq", "--object", "cube"], "robotiq"),
    "synthesize --max-attempts 0": (["synthesize", "--object", "cube", "--max-attempts", "0"], "max_attempts must be"),
    "synthesize --time-limit -1": (["synthesize", "--object", "cube", "--time-limit", "-1"], "time_limit must be"),
    "synthesize --workers -1": (["synthesize", "--object", "cube", "--workers", "-1"], "--workers must be"),
    # study: configuration is validated before anything runs
    "study --priors": (["study", "aggregate", "--hand", "leap", "--priors", "normal:0.7,0.1,slippery"],
                       "cannot parse prior 'slippery'"),
    "study --priors JSON": (["study", "aggregate", "--hand", "leap", "--priors", '{"type": "point"}'],
                            "missing the field 'value'"),
    "study --hand": (["study", "aggregate", "--hand", "robotiq"], "unknown hand 'robotiq'"),
    "study --n 0": (["study", "aggregate", "--hand", "leap", "--n", "0"], "n (seeds per object) must be"),
    "study --beta": (["study", "aggregate", "--hand", "leap", "--beta", "1.5"], "beta must be"),
    "study --mu-nom": (["study", "aggregate", "--hand", "leap", "--mu-nom", "1e200"], "mu_nom must be"),
    "study --seed -1": (["study", "aggregate", "--hand", "leap", "--seed", "-1"], "seed (bootstrap) must be an integer in [0,"),
    "study --beta-grid": (["study", "aggregate", "--hand", "leap", "--beta-grid", "0,2"], "beta_grid must be"),
    "study --mus": (["study", "aggregate", "--hand", "leap", "--mus", "-1"], "mus must be"),
    "study --n-boot": (["study", "aggregate", "--hand", "leap", "--n-boot", "-1"], "n_boot must be"),
    "study --time-limit": (["study", "aggregate", "--hand", "leap", "--time-limit", "nan"], "time_limit must be"),
    "study --max-attempts": (["study", "aggregate", "--hand", "leap", "--max-attempts", "0"], "max_attempts must be"),
    "study --objects teapot": (["study", "aggregate", "--hand", "leap", "--objects", "teapot"], "cannot load object 'teapot'"),
    "study --objects missing": (["study", "aggregate", "--hand", "leap", "--objects", "{d}/missing.obj"], "mesh file not found"),
    "study --arms": (["study", "aggregate", "--hand", "leap", "--arms", "foo@adverse"], "objective must be one of"),
    "study --pool-prior": (["study", "aggregate", "--hand", "leap", "--pool-prior", "slippery"], "cannot parse prior"),
    "unknown command": (["teleport"], "unknown command 'teleport'"),
}


@pytest.mark.parametrize("name", sorted(CLI_CASES))
def test_cli_refuses_bad_input_in_one_line(name, bad_files, tmp_path, monkeypatch, capsys):
    argv, words = CLI_CASES[name]
    argv = [a.replace("{d}", str(bad_files)) for a in argv]
    if argv[0] in ("study", "synthesize"):
        argv += ["--out", str(tmp_path / "out")]
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("FIRMOPT_YCB_DIR", raising=False)
    try:
        with budget():
            try:
                code = main(argv)
            except SystemExit as exc:  # argparse
                code = exc.code
    except Hang as exc:
        pytest.fail(f"hang: {exc}")
    out, err = capsys.readouterr()
    assert code in (1, 2), f"exit {code}: {out}{err}"
    assert "Traceback" not in err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines and "error: " in lines[-1] and words.lower() in lines[-1].lower(), err
    if code == 1:
        assert len(lines) == 1, err  # one line, no solver noise
    assert not list(tmp_path.glob("out*"))  # nothing written
    for name in ("random_records.jsonl", "garbage_tail.jsonl"):  # a file not ours is never truncated
        assert (bad_files / name).stat().st_size >= 390


def test_help_shows_the_real_default_pool_name(capsys):
    """``firmopt synthesize --help`` names the default file the command writes."""
    from firmopt.problems.cli import DEFAULT_OUT, default_out

    with pytest.raises(SystemExit):
        main(["synthesize", "--help"])
    assert DEFAULT_OUT in "".join(capsys.readouterr().out.split())  # argparse wraps long words
    real = default_out("allegro", "cylinder", "risk_min_weight", "normal:0.7,0.1", 0.9)
    assert str(real) == "firmopt_out/allegro_cylinder_risk_min_weight_normal_0.7,0.1_beta0.9.jsonl"
    pattern = DEFAULT_OUT.replace("<hand>", "allegro").replace("<object>", "cylinder").replace(
        "<objective>", "risk_min_weight").replace("<prior>", "normal_0.7,0.1").replace("<beta>", "0.9")
    assert str(real) == pattern.replace("[-on-<arm>]", "")
    on_arm = default_out("allegro", "cylinder", "risk_min_weight", "normal:0.7,0.1", 0.9, arm="panda")
    assert str(on_arm) == pattern.replace("[-on-<arm>]", "-on-panda")  # a floating and an arm pool never share a file


# ------------------------------------------------------------------------ real processes
def _firmopt(*argv: str, cwd: Path, timeout: float = 90) -> subprocess.CompletedProcess:
    try:
        return subprocess.run([sys.executable, "-m", "firmopt.cli", *argv], capture_output=True, text=True,
                              cwd=cwd, timeout=timeout, env={**os.environ, "OMP_NUM_THREADS": "1"})
    except subprocess.TimeoutExpired:
        pytest.fail(f"hang: firmopt {' '.join(argv)} ran past {timeout} s")


def test_processes_json_mixture_prior_and_refused_pool(tmp_path):
    """The issue's two process-level cases: a JSON mixture through ``--prior`` certifies (it used to be
    cut at every ``,{``) and ``synthesize -n 0`` refuses instead of printing "0/0 seeds accepted"."""
    ok = _firmopt("certify", "--prior", f"nominal,{MIXTURE}", "--q-beta", "none", cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    assert ok.stdout.count(MIXTURE) == len(example_grasps()) + 1 and "Traceback" not in ok.stderr  # rows + summary
    bad = _firmopt("synthesize", "-n", "0", cwd=tmp_path)
    assert bad.returncode == 1 and "0/0" not in bad.stderr + bad.stdout
    assert bad.stderr.strip() == "firmopt synthesize: error: -n must be an integer in [1, 1000000], got 0"


def test_the_fuzz_table_covers_the_issue():
    """How many kinds of bad input the module runs (reported in the work package)."""
    n = len(API_REFUSED) + len(FILE_CASES) + len(SYNTHESIS_REFUSED) + len(POOL_REFUSED) + len(API_ANSWERED) + len(CLI_CASES)
    assert n >= 200
