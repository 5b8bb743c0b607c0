"""Certify grasp records (JSON/JSONL/NPZ pools) against friction priors and write a table.

Without a file, the built-in example grasps are certified. One row per grasp and prior; a
summary of certified fractions follows. ``--records`` keeps every certificate as JSONL and makes
long runs resumable (certificates already in the file, made with the same settings, are not
recomputed).

A pool streams through the command: the file is read lazily (a JSONL pool line by line, in one
pass to count and check it, one to certify, one for the table), the certificates go to the
executor in a bounded window and to the record file as they finish, and the table and summary
are written from the record file row by row, so memory stays flat from ``10^3`` to ``10^5``
grasps (``firmopt.studies.bench_certify_pool``). Without ``--records`` the certificates go to a
temporary record file, deleted at the end.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections import Counter, deque
from pathlib import Path
from typing import Callable, Iterable, Iterator

from ..certificate import Certificate, certify
from ..friction import check_beta
from ..prior_specs import parse_prior, parse_priors, split_prior_specs
from ..grasp import Grasp, iter_grasps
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


def certificate_rows(grasps: Iterable[Grasp], certs: Iterable[Certificate], prior_names: list[str]) -> list[dict]:
    """Table rows (``TABLE_COLUMNS``) for certificates listed grasp-major, prior-minor."""
    return list(_rows(grasps, iter(certs), prior_names))


def _rows(grasps: Iterable[Grasp], certs: Iterator[Certificate], prior_names: list[str]) -> Iterator[dict]:
    for g in grasps:
        for pname in prior_names:
            c = next(certs)
            row = {"grasp": g.id, "object": g.object or "", "hand": g.hand or "", "n_c": g.n_contacts, "prior": pname}
            row.update({f: getattr(c, f) for f in TABLE_COLUMNS if f not in row and hasattr(c, f)})
            yield row


class _Summary:
    """The certified fractions per prior, counted row by row."""

    def __init__(self, prior_names: list[str]):
        self.prior_names = prior_names
        self.counts = {p: Counter() for p in prior_names}

    def add(self, row: dict) -> dict:
        c = self.counts[row["prior"]]
        fc = row["eps_nom"] > 0
        c.update(n=1, cert=bool(row["certified"]), fc=fc, sens=fc and not row["certified"])
        return row

    def text(self, beta: float, wrench_space: str) -> str:
        lines = [f"\nCertified at beta = {beta:g} (eps_beta > 0, {wrench_space} wrench space):"]
        for p in self.prior_names:
            c = self.counts[p]
            n, cert = c["n"], c["cert"]
            lines.append(f"  {p:<10} {cert}/{n} certified ({100.0 * cert / max(n, 1):.1f}%), "
                         f"{c['fc']}/{n} force-closed at mu_nom, {c['sens']} friction-sensitive")
        return "\n".join(lines)


def _pool(files: list[Path]) -> Callable[[], Iterator[Grasp]]:
    """A function that reads the grasps of ``files`` again, lazily, at each call (default: the examples)."""
    if not files:
        from ..examples import example_grasps

        return lambda: iter(example_grasps())
    return lambda: (g for f in files for g in iter_grasps(f))


def run(args: argparse.Namespace) -> int:
    grasps = _pool(args.files)
    n_grasps = sum(1 for _ in grasps())  # every record read and checked before any long run
    if args.files and not n_grasps:
        raise ValueError(f"no grasp records in {', '.join(map(str, args.files))}")
    prior_names = split_prior_specs(args.prior)
    priors = parse_priors(prior_names, "--prior")
    q_beta = args.q_beta
    if q_beta == "auto":
        q_beta = "exact" if n_grasps <= AUTO_Q_BETA_LIMIT else "none"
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
    dicts = [prior.to_dict() for prior in priors]
    with tempfile.TemporaryDirectory(prefix="firmopt-certify-") as scratch:
        records = args.records if args.records is not None else Path(scratch) / "certificates.jsonl"
        # one file may hold the certificates of several settings: the fingerprint is part of the key
        with RunLog(records, key=_record_key) as log:
            inflight: set[tuple] = set()  # units handed to the executor, their records not yet appended

            def missing(skip_inflight: bool) -> Iterator[tuple]:
                """(grasp, prior) units not in the log (nor in flight: a repeated grasp id is certified once)."""
                for g in grasps():
                    for pname, prior in zip(prior_names, dicts):
                        key = (g.id, pname, settings[pname])
                        if key not in log and not (skip_inflight and key in inflight):
                            if skip_inflight:
                                inflight.add(key)
                            yield g, pname, prior

            def landed(record: dict) -> dict:
                inflight.discard(_record_key(record))
                return record

            total = sum(1 for _ in missing(False))
            jobs = ((g.to_dict(), prior, kw, pname, settings[pname]) for g, pname, prior in missing(True))
            execute(_certify_one, jobs, log, executor=executor, chunksize=8, ordered=True, record=landed,
                    progress=Progress(desc="certify", unit="cert", total=total, enabled=total >= 20))
            summary = _Summary(prior_names)
            certs = (Certificate.from_dict(log.get((g.id, p, settings[p]))) for g in grasps() for p in prior_names)
            rows: Iterable[dict] = map(summary.add, _rows(grasps(), certs, prior_names))
            shown = n_grasps * len(prior_names) <= 60
            if shown:
                rows = list(rows)  # few enough to print too
            if args.out is not None:
                md, csv = write_table(args.out, rows, TABLE_COLUMNS,
                                      title=f"firmopt certificates (beta = {args.beta:g}, {args.wrench_space} wrench space)")
                print(f"wrote {md} and {csv}", file=sys.stderr)
            if shown:
                print(markdown_table(rows, TABLE_COLUMNS), end="")
            else:
                deque(rows, maxlen=0)  # the summary counts every row (written to the table, if any)
    print(summary.text(args.beta, args.wrench_space))
    return 0
