"""Study configuration: the settings of one study run (validated once) and the objects it names.

Names: a synthesis *arm* (:class:`Arm`) is an objective and the prior it is run with; a *pool* is
the grasps one arm produced for one hand, tagged ``"<hand>/<objective>@<prior>"`` (the tag
qualifies grasp ids in the score records, as two arms give their grasps the same ids).
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from firmopt.friction import check_beta

from firmopt.prior_specs import parse_prior, split_prior_specs
from firmopt.runs import EXECUTORS, Executor, make_executor
from firmopt.solvers import DEFAULT_QP_SOLVER
from firmopt.validation import check_int

__all__ = ["StudyError", "StudyConfig", "Arm", "resolve_objects", "file_name", "QUICK_TIME_LIMIT"]

#: Seconds per seed of the ``--quick`` presets: bounds a quick run when seeds keep failing
#: (:meth:`GraspSynthesis.solve` checks it between attempts). ``--full`` has no limit.
QUICK_TIME_LIMIT = 60.0


class StudyError(RuntimeError):
    """A study cannot produce its tables (e.g. a stage produced no usable grasps)."""


def file_name(text: str) -> str:
    """``text`` as a file or folder name (runs of other characters become ``-``)."""
    return re.sub(r"[^A-Za-z0-9_.@+-]+", "-", text).strip("-")


@dataclass(frozen=True)
class Arm:
    """One synthesis setting: an objective (:data:`firmopt.problems.OBJECTIVES`) and the prior it
    is run with (the risk objectives optimize at ``v_beta`` of that prior; ``min_weight`` ignores
    it except for the certificate stored with each grasp)."""

    objective: str
    prior: str

    def __post_init__(self):
        from firmopt.problems import OBJECTIVES

        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {self.objective!r}")
        parse_prior(self.prior)

    @classmethod
    def parse(cls, spec: str, default_prior: str) -> "Arm":
        """``"objective"`` or ``"objective@prior"``."""
        objective, _, prior = str(spec).partition("@")
        return cls(objective.strip(), prior.strip() or default_prior)

    @property
    def tag(self) -> str:
        return f"{self.objective}@{self.prior}"

    @property
    def folder(self) -> str:
        return file_name(self.tag)


def _tuple(value: Any, conv=lambda x: x) -> tuple:
    if isinstance(value, (str, bytes, Path)):
        value = [value]
    return tuple(conv(v) for v in value)


@dataclass(frozen=True)
class StudyConfig:
    """Settings of one study run (validated here; recorded in ``config.json`` and ``summary.md``).

    Parameters
    ----------
    study : str
        Study name (``firmopt.studies.STUDIES``).
    hands : tuple of str
        Hands (``firmopt.robots.available_hands()``); tables give each hand and, for several, the
        combination.
    objects : tuple of str
        Object names: presets (``firmopt.objects.available()``), YCB names (``mustard_bottle``,
        ``006_mustard_bottle``, ``ycb:...``; need ``ycb_root`` or ``$FIRMOPT_YCB_DIR``) or mesh files.
    n : int
        Synthesis seeds per hand x object (seeds ``0..n-1``).
    out : Path
        Output folder (pools and records shared by the studies run into it).
    priors : tuple of str
        Friction priors (:func:`firmopt.prior_specs.parse_prior` specs). The first is the
        *reference* prior (the paper's nominal N(0.7, 0.1^2)), the last the *stress* prior of the
        friction-sensitivity, synthesis, predictive and certification analyses (the adverse mixture).
    beta : float
        Confidence level of ``eps_beta`` (paper: 0.9).
    beta_grid : tuple of float
        Confidence levels of the beta sweeps (``fig:corrdegrade``, ``fig:beta_sensitivity``).
    mu_nom : float
        Nominal friction of ``eps_nom`` and ``l_star``, and the nominal trial friction.
    mus : tuple of float
        Trial frictions of the simulation studies (must include ``mu_nom``).
    n_edges, normalization, qp_solver
        Wrench convention and QP back end of every certificate.
    objective, pool_prior : str
        The arm that synthesizes the evaluated pool (default FRoGGeR's ``min_weight``, as the
        paper's pools).
    arms : tuple of str
        Synthesis-study arms, ``"objective[@prior]"``; compared at matched budget (same seeds,
        attempts and time limit).
    max_attempts : int
        Sampled initial conditions per seed.
    time_limit : float or None
        Seconds per seed.
    lift_per_object : int or None
        Grasps per object in the lift subset (first by seed; None: all).
    pools : tuple of (label, path)
        External pool files for the cross-dataset study.
    own_pool : bool
        Cross-dataset: also score the pool synthesized here.
    n_boot : int
        Bootstrap resamples.
    seed : int
        Seed of the bootstrap resampling.
    workers : int
        Worker processes (local) or tasks in flight (ray, 0: unlimited).
    executor : {"local", "ray"}
    ray_address : str or None
    mode : {"quick", "full", "custom"}
        Which size preset produced the defaults (recorded).
    ycb_root : Path or None
    progress : bool
        Progress bars.
    command : str
        The command line that started the run (recorded in ``summary.md``).
    """

    study: str
    hands: tuple[str, ...]
    objects: tuple[str, ...]
    n: int
    out: Path
    priors: tuple[str, ...] = ("nominal", "adverse")
    beta: float = 0.9
    beta_grid: tuple[float, ...] = (0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99)
    mu_nom: float = 0.7
    mus: tuple[float, ...] = (0.2, 0.3, 0.4, 0.7)
    n_edges: int = 8
    normalization: str = "unit_normal"
    qp_solver: str = DEFAULT_QP_SOLVER
    objective: str = "min_weight"
    pool_prior: str = "adverse"
    arms: tuple[str, ...] = ("min_weight", "risk_min_weight@nominal", "risk_min_weight@adverse", "risk_l1@adverse")
    max_attempts: int = 10
    time_limit: float | None = None
    lift_per_object: int | None = None
    pools: tuple[tuple[str, Path], ...] = ()
    own_pool: bool = True
    n_boot: int = 2000
    seed: int = 0
    workers: int = 1
    executor: str = "local"
    ray_address: str | None = None
    mode: str = "custom"
    ycb_root: Path | None = None
    progress: bool = True
    command: str = ""

    def __post_init__(self):
        from firmopt.robots import available_hands
        from firmopt.solvers import check_solver
        from firmopt.wrench import Convention, check_mu

        from . import STUDIES

        if self.study not in STUDIES:
            raise ValueError(f"study must be one of {', '.join(STUDIES)}, got {self.study!r}")
        hands = _tuple(self.hands, str)
        if not hands:
            raise ValueError("hands must name at least one hand")
        bad = [h for h in hands if h not in available_hands()]
        if bad:
            raise ValueError(f"unknown hand {bad[0]!r}; hands must be among {', '.join(available_hands())}")
        if len(set(hands)) != len(hands):
            raise ValueError(f"hands must be distinct, got {hands}")
        object.__setattr__(self, "hands", hands)
        objs = _tuple(self.objects, str)
        if len(set(objs)) != len(objs):
            raise ValueError(f"objects must be distinct, got {objs}")
        object.__setattr__(self, "objects", objs)
        if int(self.n) != self.n or self.n < 1:
            raise ValueError(f"n (seeds per object) must be an integer >= 1, got {self.n!r}")
        object.__setattr__(self, "n", int(self.n))
        object.__setattr__(self, "out", Path(self.out))
        # one string is a list of specs, split as the CLI splits it
        specs = split_prior_specs(self.priors) if isinstance(self.priors, str) else self.priors
        priors = _tuple(specs, lambda p: str(p).strip())
        if not priors:
            raise ValueError("priors must name at least one prior")
        for p in priors:
            parse_prior(p)
        if len(set(priors)) != len(priors):
            raise ValueError(f"priors must be distinct, got {priors}")
        object.__setattr__(self, "priors", priors)
        object.__setattr__(self, "beta", check_beta(self.beta))
        grid = tuple(sorted({check_beta(b, "beta_grid") for b in _tuple(self.beta_grid, float)}))
        if not grid:
            raise ValueError("beta_grid must hold at least one confidence level")
        object.__setattr__(self, "beta_grid", grid)
        object.__setattr__(self, "mu_nom", check_mu(self.mu_nom, "mu_nom"))
        mus = tuple(sorted({float(m) for m in _tuple(self.mus, float)}))
        if not mus or any(not (math.isfinite(m) and m > 0) for m in mus):
            raise ValueError(f"mus must be trial frictions > 0, got {self.mus!r}")
        object.__setattr__(self, "mus", mus)
        Convention(self.n_edges, self.normalization)
        check_solver(self.qp_solver)
        Arm(self.objective, self.pool_prior)
        arms = tuple(Arm.parse(a, self.pool_prior).tag for a in _tuple(self.arms, str))
        if len(set(arms)) != len(arms):
            raise ValueError(f"arms must be distinct, got {arms}")
        object.__setattr__(self, "arms", arms)
        if int(self.max_attempts) != self.max_attempts or self.max_attempts < 1:
            raise ValueError(f"max_attempts must be an integer >= 1, got {self.max_attempts!r}")
        if self.time_limit is not None and not (math.isfinite(self.time_limit) and self.time_limit > 0):
            raise ValueError(f"time_limit must be > 0 seconds or None, got {self.time_limit!r}")
        if self.lift_per_object is not None and (int(self.lift_per_object) != self.lift_per_object
                                                 or self.lift_per_object < 1):
            raise ValueError(f"lift_per_object must be an integer >= 1 or None, got {self.lift_per_object!r}")
        pools = []
        for item in self.pools:
            label, path = item if isinstance(item, (tuple, list)) else (None, item)
            path = Path(path)
            pools.append((str(label or path.stem.split(".")[0]), path))
        labels = [label for label, _ in pools]
        if len(set(labels)) != len(labels):
            raise ValueError(f"pool labels must be distinct, got {labels}")
        object.__setattr__(self, "pools", tuple(pools))
        if int(self.n_boot) != self.n_boot or self.n_boot < 1:
            raise ValueError(f"n_boot must be an integer >= 1, got {self.n_boot!r}")
        check_int(self.seed, "seed (bootstrap)", low=0, high=2**32 - 1)  # numpy seeds are unsigned 32-bit
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}, got {self.executor!r}")
        low = 0 if self.executor == "ray" else 1
        if int(self.workers) != self.workers or self.workers < low:
            raise ValueError(f"workers must be an integer >= {low} for the {self.executor} executor, got {self.workers!r}")
        if self.mode not in ("quick", "full", "custom"):
            raise ValueError(f"mode must be 'quick', 'full' or 'custom', got {self.mode!r}")
        if self.ycb_root is not None:
            object.__setattr__(self, "ycb_root", Path(self.ycb_root))

    # ------------------------------------------------------------------ derived settings
    @property
    def reference_prior(self) -> str:
        """The first prior (the paper's nominal)."""
        return self.priors[0]

    @property
    def stress_prior(self) -> str:
        """The last prior (the paper's adverse)."""
        return self.priors[-1]

    @property
    def main_group(self) -> str:
        """The hand group the headline numbers and figures report: the hand, or ``"combined"`` for
        several (:func:`hand_groups`)."""
        return "combined" if len(self.hands) > 1 else self.hands[0]

    @property
    def eval_arm(self) -> Arm:
        return Arm(self.objective, self.pool_prior)

    @property
    def synthesis_arms(self) -> tuple[Arm, ...]:
        return tuple(Arm.parse(a, self.pool_prior) for a in self.arms)

    @property
    def seeds(self) -> range:
        return range(self.n)

    @property
    def study_dir(self) -> Path:
        return self.out / self.study

    @property
    def records_dir(self) -> Path:
        return self.out / "records"

    def executor_(self) -> Executor:
        return make_executor(self.executor, self.workers, self.ray_address)

    def replace(self, **changes) -> "StudyConfig":
        return replace(self, **changes)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["out"] = str(self.out)
        d["ycb_root"] = None if self.ycb_root is None else str(self.ycb_root)
        d["pools"] = [[label, str(path)] for label, path in self.pools]
        return d

    def synthesis_budget(self) -> dict:
        """Per-seed budget of every pool (:meth:`GraspSynthesis.solve` options)."""
        return {"max_attempts": self.max_attempts, "time_limit": self.time_limit}

    def problem_options(self) -> dict:
        """:class:`GraspSynthesis` options of every pool."""
        return {"beta": self.beta, "n_edges": self.n_edges, "mu_nom": self.mu_nom, "qp_solver": self.qp_solver}

    def score_settings(self) -> dict:
        """What a score record depends on besides its key (a changed setting is a new key)."""
        from firmopt.inscribed import DEFAULT_TOL

        return {"mu_nom": self.mu_nom, "n_edges": self.n_edges, "normalization": self.normalization,
                "qp_solver": self.qp_solver, "tol": DEFAULT_TOL}


def resolve_objects(cfg: StudyConfig) -> dict[str, Any]:
    """The configured objects by their configured name (``firmopt.objects.Object``).

    Names: presets, YCB names (``mustard_bottle``, ``006_mustard_bottle``, ``ycb:...``), mesh files,
    and object ids as grasp records store them (``mesh:<path>``, ``box(extents=[...],mass=...)``).
    """
    import firmopt.objects as objects
    from firmopt.problems.cli import resolve_object

    root = cfg.ycb_root
    out = {}
    for name in cfg.objects:
        try:
            if name.startswith("ycb:"):
                out[name] = objects.ycb(name[4:], root=root)
            elif name.startswith("mesh:") or "(" in name:
                out[name] = objects.from_id(name)
            else:
                out[name] = resolve_object(name, root)
        except (ValueError, FileNotFoundError) as exc:
            raise ValueError(
                f"cannot load object {name!r} ({exc}); YCB meshes need --ycb-root or $FIRMOPT_YCB_DIR, "
                "or leave the object out with --objects"
            ) from None
    if not out:
        raise ValueError("objects must name at least one object")
    return out
