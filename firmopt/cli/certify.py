"""Certify grasp records (JSON/JSONL/NPZ pools) against friction priors and write a table.

Without a file, the built-in example grasps are certified. One row per grasp and prior; a
summary of certified fractions follows. ``--records`` keeps every certificate as JSONL and makes
long runs resumable (certificates already in the file, made with the same settings, are not
recomputed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..certificate import Certificate, certify
from ..friction import check_beta
from ..prior_specs import parse_prior, parse_priors, split_prior_specs
from ..grasp import Grasp, load_grasps
from ..records import markdown_table, write_table
from ..runs import Progress, RunLog, execute, fingerprint
from ..runs.cli import add_executor_arguments, executor_from_args
from ..solvers import DEFAULT_QP_SOLVER, available_solvers, check_solver
from ..wrench import WRENCH_SPACES, Convention, check_mu

__all__ = ["add_arguments", "run", "certificate_rows", "TABLE_COLUMNS"]

TABLE_COLUMNS = (
    "grasp", "object", "hand", "n_c", "prior", "v_beta", "eps_nom", "eps_beta", "q_beta",
    "l_star", "l_star_beta", "mu_star", "beta_c", "certified", "status",
)
#: Above this many grasps ``--q-beta auto`` skips Q_beta (adaptive quadrature: many hulls per grasp).
AUTO_Q_BETA_LIMIT = 100


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="*", type=Path, help="grasp record files (default: the built-in examples)")
    parser.add_argument("--prior", default="nominal,adverse",
                        help="comma-separated priors: nominal, adverse, normal:M,S, uniform:L,H, point:V or JSON "
                             "descriptions (mixtures), or a JSON list of them (default nominal,adverse)")
    parser.add_argument("--beta", type=float, default=0.9, help="confidence level in (0, 1) (default 0.9)")
    parser.add_argument("--mu-nom", type=float, default=0.7, help="nominal friction (default 0.7)")
    parser.add_argument("--n-edges", type=int, default=8, help="friction-cone edges (default 8)")
    parser.add_argument("--normalization", choices=("unit_normal", "unit_edge"), default="unit_normal")
    parser.add_argument("--wrench-space", choices=WRENCH_SPACES, default="l1",
                        help="l1: the hull of the cones (one shared force budget, default); linf: their Minkowski "
                             "sum (independent fingers, each limited)")
    parser.add_argument("--qp-solver", default=DEFAULT_QP_SOLVER, help=f"QP back end: {', '.join(available_solvers)}")
    parser.add_argument("--lp-solver", default=None, help="LP back end (default: paired with the QP back end)")
    parser.add_argument("--method", choices=("qhull", "lp"), default="qhull", help="inscribed-radius method")
    parser.add_argument("--q-beta", choices=("auto", "exact", "mc", "none"), default="auto",
                        help=f"Q_beta computation (auto: exact up to {AUTO_Q_BETA_LIMIT} grasps, else none)")
    parser.add_argument("--out", type=Path, default=None, help="write the table to OUT.md and OUT.csv")
    parser.add_argument("--records", type=Path, default=None,
                        help="append every certificate to this JSONL file (resumable)")
    add_executor_arguments(parser)


def _settings_key(prior: dict, kw: dict) -> str:
    """What a stored certificate depends on besides the grasp (:func:`firmopt.runs.fingerprint`):
    records made with other settings are not reused on resume."""
    return fingerprint({"prior": prior, **kw})


def _certify_one(job: tuple[dict, dict, dict, str, str]) -> dict:
    grasp_dict, prior_dict, kw, prior_name, settings = job
    cert = certify(Grasp.from_dict(grasp_dict), parse_prior(prior_dict), **kw)
    return dict(cert.to_dict(), prior_name=prior_name, settings=settings)


def _record_key(rec: dict) -> tuple:
    return rec.get("grasp_id"), rec.get("prior_name"), rec.get("settings")


def certificate_rows(grasps: list[Grasp], certs: list[Certificate], prior_names: list[str]) -> list[dict]:
    """Table rows (``TABLE_COLUMNS``) for certificates listed grasp-major, prior-minor."""
    rows = []
    k = 0
    for g in grasps:
        for pname in prior_names:
            c = certs[k]
            k += 1
            row = {"grasp": g.id, "object": g.object or "", "hand": g.hand or "", "n_c": g.n_contacts, "prior": pname}
            row.update({f: getattr(c, f) for f in TABLE_COLUMNS if f not in row and hasattr(c, f)})
            rows.append(row)
    return rows


def _summary(rows: list[dict], prior_names: list[str], beta: float) -> str:
    lines = [f"\nCertified at beta = {beta:g} (eps_beta > 0):"]
    for p in prior_names:
        sub = [r for r in rows if r["prior"] == p]
        n = len(sub)
        cert = sum(bool(r["certified"]) for r in sub)
        fc = sum(r["eps_nom"] > 0 for r in sub)
        sens = sum(r["eps_nom"] > 0 and not r["certified"] for r in sub)
        lines.append(f"  {p:<10} {cert}/{n} certified ({100.0 * cert / max(n, 1):.1f}%), "
                     f"{fc}/{n} force-closed at mu_nom, {sens} friction-sensitive")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if args.files:
        grasps: list[Grasp] = []
        for f in args.files:
            grasps.extend(load_grasps(f))
        if not grasps:
            raise ValueError(f"no grasp records in {', '.join(map(str, args.files))}")
    else:
        from ..examples import example_grasps

        grasps = example_grasps()
    prior_names = split_prior_specs(args.prior)
    priors = parse_priors(prior_names, "--prior")
    q_beta = args.q_beta
    if q_beta == "auto":
        q_beta = "exact" if len(grasps) <= AUTO_Q_BETA_LIMIT else "none"
    executor = executor_from_args(args)
    kw = dict(beta=args.beta, mu_nom=args.mu_nom, n_edges=args.n_edges, normalization=args.normalization,
              qp_solver=args.qp_solver, lp_solver=args.lp_solver, method=args.method,
              q_beta_method=None if q_beta == "none" else q_beta)
    if args.wrench_space != "l1":  # only then: the settings fingerprint of an L1 run is the one it always had
        kw["wrench_space"] = args.wrench_space
    # fail fast on bad options, before any long run
    check_beta(args.beta)
    check_mu(args.mu_nom, "--mu-nom")
    Convention(args.n_edges, args.normalization)
    check_solver(args.qp_solver)
    if args.lp_solver is not None:
        check_solver(args.lp_solver)

    settings = {pname: _settings_key(prior.to_dict(), kw) for pname, prior in zip(prior_names, priors)}
    # one file may hold the certificates of several settings: the fingerprint is part of the key
    with RunLog(args.records, key=_record_key) as log:
        jobs = [(g.to_dict(), prior.to_dict(), kw, pname, settings[pname]) for g in grasps
                for pname, prior in zip(prior_names, priors) if (g.id, pname, settings[pname]) not in log]
        execute(_certify_one, jobs, log, executor=executor, chunksize=8, ordered=True,
                progress=Progress(desc="certify", unit="cert", total=len(jobs), enabled=len(jobs) >= 20))
    certs = [Certificate.from_dict(log.get((g.id, p, settings[p]))) for g in grasps for p in prior_names]
    rows = certificate_rows(grasps, certs, prior_names)
    if args.out is not None:
        md, csv = write_table(args.out, rows, TABLE_COLUMNS, title=f"firmopt certificates (beta = {args.beta:g})")
        print(f"wrote {md} and {csv}", file=sys.stderr)
    if len(rows) <= 60:
        print(markdown_table(rows, TABLE_COLUMNS), end="")
    print(_summary(rows, prior_names, args.beta))
    return 0
