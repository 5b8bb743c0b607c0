"""Risk-sensitive grasp synthesis as a declarative CasADi program solved by Ipopt.

The paper's problem ``prob:rsrgs``: find a palm pose and joint angles whose fingertips touch the
object and whose grasp keeps force closure in the adverse tail of the friction prior. As in
FRoGGeR, force closure enters the NLP through the *lifted* min-weight LP ``W(mu) alpha = 0``,
``1'alpha = 1``, ``alpha >= l``, maximize ``l`` (in slack form, :mod:`problems.program`). The
objectives (chosen by name):

``"min_weight"``
    FRoGGeR's ``l_star`` at ``mu_nom`` (the baseline).
``"risk_min_weight"``
    the paper's ``l_star^(beta)``: the same program at the risk-adjusted friction ``v_beta``.
``"risk_l1"``
    ours: the largest L1 ball (torques scaled by the object's size) inscribed in the wrench
    space at ``v_beta`` (a lower bound of ``eps_beta`` up to the scale; it keeps depending on
    ``mu`` where ``l_star`` saturates at ``1/m`` because the normals balance). Solved after a
    ``risk_min_weight`` phase that makes the grasp force-closed, warm-started from ray-shooting LPs.

Both min-weight objectives reward ``m l`` up to ``l_target`` only (:data:`L_TARGET`).

The pieces: :mod:`problems.program` declares the symbols and keeps the user's terms,
:mod:`problems.nlp` assembles and compiles each phase once (:meth:`GraspSynthesis.build`; solving
again only changes the numbers), :mod:`problems.attempts` samples, solves, checks with
independent code (:mod:`problems.checks`), repairs collisions with Coal-linearized rows
(:mod:`problems.collision`) and certifies, :mod:`problems.result` holds what comes back. The
benchmark: ``python -m firmopt.studies.bench_synthesis``.

Users add their own terms before :meth:`GraspSynthesis.solve`, CasADi ``Opti`` style::

    prob = GraspSynthesis(hand, obj, prior=fo.friction.ADVERSE, beta=0.9)
    prob.subject_to(prob.palm_position[2] >= 0.02)      # palm above the object's centre
    prob.add_cost(1e-2 * casadi.sumsqr(prob.q - hand.q_open))   # minimize(...) replaces the objective
    h = prob.parameter()                                 # set per solve, compiled once
    prob.subject_to(prob.palm_position[2] <= h)
    prob.set_value(h, 0.08)
    prob.set_initial(prob.q, hand.q_open)                # where the first attempt starts
    result = prob.solve(seed=0)
    result.value(prob.contact_points)                    # any expression at the answer
    print(result.debug())                                # user rows active/violated at rejected attempts
"""

from __future__ import annotations

import time
from typing import Any, Iterable, Mapping

import numpy as np

from firmopt.friction import NOMINAL, Prior, check_beta

from firmopt.prior_specs import parse_prior
from firmopt.solvers import DEFAULT_QP_SOLVER, check_solver, default_lp_solver
from firmopt.validation import check_choice, check_int, check_nonnegative, check_number, check_positive
from firmopt.wrench import Convention, check_mu

from .attempts import run_attempts
from .checks import object_clearances, object_distance
from .collision import WitnessSlots
from .edges import edge_rows
from .nlp import SYNTHESIS_IPOPT_OPTIONS, CompiledNLP, centroid_cost, compile_phase
from .program import SynthesisProgram
from .result import STATUSES, AttemptRecord, SynthesisResult
from .samplers import InitialGuess, SamplerConfig, principal_axes, sampler_for

__all__ = ["GraspSynthesis", "SynthesisResult", "AttemptRecord", "OBJECTIVES", "STATUSES", "L_TARGET", "DEFAULT_PAD_ANGLE",
           "SYNTHESIS_IPOPT_OPTIONS"]

OBJECTIVES = ("min_weight", "risk_min_weight", "risk_l1")
#: Default ``disturbance_retries`` of :class:`GraspSynthesis`.
DISTURBANCE_RETRIES = 3

#: Default ``l_target``: the min-weight objectives reward ``m l`` up to this level only. ``l`` saturates
#: at ``1/m`` on every grasp whose normals balance, so pushing the last 30% makes Ipopt drive all m
#: weights to one value for little change of the grasp, at many times the iterations
#: (``studies/bench_synthesis.py``).
L_TARGET = 0.7

#: Default ``pad_angle`` (rad): contact normals within 70 degrees of the pad axis, on the pad and the
#: rounded part of the tip, never on the side (90 degrees) or the back of a fingertip. On Allegro a
#: 60-degree cone cost certified grasps and Ipopt iterations that 70 degrees does not
#: (``python -m firmopt.studies.bench_synthesis --pad-angle``).
DEFAULT_PAD_ANGLE = float(np.deg2rad(70.0))

#: Rows (slots) of the Coal-linearized hand-object and self-collision constraints of a repair round.
OBJECT_SLOTS = 6
PAIR_SLOTS = 6


class GraspSynthesis(SynthesisProgram):
    """A grasp-synthesis problem for one hand and one object (see the module docstring); its
    symbols and the ``Opti``-style methods are those of :class:`problems.program.SynthesisProgram`.

    Parameters
    ----------
    hand : firmopt.robots.Hand or str
        A floating hand; a hand on an arm (``robots.load(hand, arm="panda", base_pose=T)``) makes
        the arm-in-the-loop problem :class:`problems.arm_synthesis.ArmGraspSynthesis`.
    obj : firmopt.objects.Object or str
    prior : Prior or str
        Friction prior of the risk objectives and of the certificate.
    beta : float
        Confidence level in (0, 1).
    objective : {"min_weight", "risk_min_weight", "risk_l1"}
    n_edges : int
        Friction-cone edges (also of the certificate).
    mu_nom : float
        Nominal friction (the ``min_weight`` objective and ``eps_nom``).
    d_min : float
        Clearance (m) between the object and hand shapes not on a fingertip link.
    d_pen : float
        Largest fingertip penetration (m) of a contact sphere into the object: the band that makes
        the contact rows inequalities. Accepted grasps sit at its bound often, so it is also about
        how deep the simulated fingertips start inside the object. 0.5 mm (default) keeps the
        penetration MuJoCo measures on the full hand under 1 mm at the median
        (``python -m firmopt.studies.bench_surfaces``) at the same acceptance and Ipopt iterations
        as 2 mm, for a few certified grasps fewer on the YCB scans (a tighter band leaves the
        contacts less room; ``python -m firmopt.studies.bench_synthesis --d-pen``).
    edge_margin : float
        Keep every contact at least this far (m) from an edge, rim or corner of the object, where the
        contact normal is ill-defined and a real fingertip slides off; 0 (default) allows edge
        contacts. The independent check rejects a grasp whose point ``edge_margin`` under a contact
        is less than ``edge_margin`` deep (then the attempt resamples). For a box or a cylinder the
        NLP also has smooth rows for it (:func:`problems.edges.edge_rows`; the interior distance
        the check uses has kinks on the medial axis, where a row built on it stalls Ipopt); for a
        mesh the check alone filters.
    pad_angle : float or None
        Half-angle (rad) of the cone about each fingertip's pad axis (``Fingertip.pad_axis``) that
        its contact normal must lie in, so fingers press with their pads, not their sides or backs
        (a smooth NLP row, :func:`problems.nlp.pad_rows`, and a condition of the independent
        check). Default :data:`DEFAULT_PAD_ANGLE`; None allows any contact direction on the sphere.
    self_margin : float
        Clearance (m) of the self-collision pairs.
    table_height : float, optional
        z (object frame) of a table plane every hand shape must stay above.
    sampler : SamplerConfig, optional
        Initial-condition settings (default: the hand's, :data:`problems.samplers.HAND_SAMPLERS`).
    ipopt_options : dict, optional
        Overrides of :data:`SYNTHESIS_IPOPT_OPTIONS` and :data:`problems.ipopt.DEFAULT_IPOPT_OPTIONS`.
    sdf_backend : str, optional
        Mesh SDF back end (``obj.casadi_sdf(backend)``).
    accept_l_star : float
        Smallest normalized min weight ``m l_star`` (at ``mu_nom``) accepted as force-closed.
    qp_solver : str
        Back end of the post-hoc certificate (checked here: an unknown or missing one raises
        :class:`firmopt.solvers.SolverNotFound` naming the installed back ends).
    l_target : float
        Normalized min weight ``m l`` in (0, 1] beyond which the min-weight objectives stop rewarding
        (a constraint ``m l <= l_target``; 1 = plain maximization). See :data:`L_TARGET`.
    lp_solver : str, optional
        LP back end of the L1 polish's warm start (``risk_l1``); default the certifier's LP back end
        for ``qp_solver`` (:func:`firmopt.solvers.default_lp_solver`).
    effort_check : bool
        Every accepted grasp carries its execution targets (:func:`firmopt.robots.execution_targets`:
        the squeeze that presses the contacts with the balanced internal forces, sized to the
        object's weight plus a disturbance, :data:`firmopt.targets.GRIP_BUDGET`). With True
        (default) a grasp whose joint torques ``tau = J^T f*`` exceed the hand's effort limits is
        rejected and the solve resamples (a post-check, like ``edge_margin``); False only records them.
    disturbance_retries : int
        Attempts (>= 0) spent, after the first grasp that passes every check but whose effort limits
        cut its squeeze below the one that resists a push of :data:`firmopt.targets.DISTURBANCE`
        weights along each object axis (``ExecutionTargets.resists_disturbance``,
        :mod:`firmopt.robots.compliance`), looking for one that resists; if none does, the closest
        is returned (squeezed as hard as the limits allow). 0 keeps the first.
    centroid_weight : float
        Weight (>= 0; 0: off) of the cost pulling the contacts' centroid onto the object's centre of
        mass in the min-weight phase (:func:`problems.nlp.centroid_cost`): a push at the centre of
        mass then has no moment about the grip, which the fingers of a servoed hand, at their effort
        limits, otherwise meet by unloading on one side while the object turns. Default (None):
        the hand description's ``centroid_weight`` (``[synthesis]`` of its ``hand.toml``: 1 on the
        RealHand L6, whose thumb reaches its effort limit first; 0 on the other built-in hands).

    Attributes
    ----------
    v_beta, mu_objective : float
        The risk-adjusted friction, and the friction at which the objective's wrench space is built
        (``mu_nom`` for ``min_weight``, else ``v_beta``).
    witness : problems.collision.WitnessSlots
        The repair rounds' collision rows.
    compilations : int
        NLPs compiled so far (a changed program or verbosity compiles again; a parameter value does not).
    """

    def __new__(cls, hand: Any = None, *args, **kwargs):
        """A hand on an arm (a :class:`firmopt.robots.Assembly`, or a hand name with ``arm=``) makes
        the arm-in-the-loop problem (:class:`problems.arm_synthesis.ArmGraspSynthesis`)."""
        from firmopt.robots import Assembly

        if cls is GraspSynthesis and (isinstance(hand, Assembly) or kwargs.get("arm") is not None):
            from .arm_synthesis import ArmGraspSynthesis

            cls = ArmGraspSynthesis
        return super().__new__(cls)

    def __init__(
        self,
        hand: Any,
        obj: Any,
        prior: Prior | str = NOMINAL,
        beta: float = 0.9,
        objective: str = "risk_min_weight",
        n_edges: int = 8,
        mu_nom: float = 0.7,
        d_min: float = 0.002,
        d_pen: float = 0.0005,
        edge_margin: float = 0.0,
        pad_angle: float | None = DEFAULT_PAD_ANGLE,
        self_margin: float = 0.0,
        table_height: float | None = None,
        sampler: SamplerConfig | None = None,
        ipopt_options: dict | None = None,
        sdf_backend: str | None = None,
        accept_l_star: float = 1e-3,
        qp_solver: str = DEFAULT_QP_SOLVER,
        l_target: float = L_TARGET,
        lp_solver: str | None = None,
        effort_check: bool = True,
        disturbance_retries: int = DISTURBANCE_RETRIES,
        centroid_weight: float | None = None,
    ):
        import firmopt.objects as objects
        import firmopt.robots as robots

        hand = robots.load(hand) if isinstance(hand, str) else hand
        obj = objects.get(obj) if isinstance(obj, str) else obj
        if not isinstance(hand, robots.Hand):
            raise ValueError(f"hand must be a firmopt.robots.Hand or a hand name, got {type(hand).__name__}")
        if not isinstance(obj, objects.Object):
            raise ValueError(f"obj must be a firmopt.objects.Object or an object name, got {type(obj).__name__}")
        self.prior = parse_prior(prior)
        self.beta = check_beta(beta)
        self.objective = check_choice(objective, "objective", OBJECTIVES)
        convention = Convention(n_edges)
        self.n_edges = convention.n_edges
        self.mu_nom = check_mu(mu_nom, "mu_nom")
        self.d_min, self.d_pen = check_nonnegative(d_min, "d_min", "m"), check_nonnegative(d_pen, "d_pen", "m")
        self.edge_margin = check_nonnegative(edge_margin, "edge_margin", "m")
        self.self_margin = check_nonnegative(self_margin, "self_margin", "m")
        self.pad_angle = None if pad_angle is None else check_number(pad_angle, "pad_angle", low=0.0, high=np.pi,
                                                                     low_open=True, unit="rad")
        self.table_height = None if table_height is None else check_number(table_height, "table_height", unit="m")
        self.sampler = sampler_for(hand.name) if sampler is None else sampler
        self.ipopt_options = {**SYNTHESIS_IPOPT_OPTIONS, **(ipopt_options or {})}
        self.accept_l_star = check_number(accept_l_star, "accept_l_star", low=0.0, high=1.0)
        self.l_target = check_number(l_target, "l_target", low=0.0, high=1.0, low_open=True)
        self.qp_solver = check_solver(qp_solver)
        self.lp_solver = default_lp_solver(self.qp_solver) if lp_solver is None else check_solver(lp_solver)
        self.effort_check = bool(effort_check)
        self.disturbance_retries = check_int(disturbance_retries, "disturbance_retries", low=0)
        self.centroid_weight = hand.centroid_weight if centroid_weight is None \
            else check_nonnegative(centroid_weight, "centroid_weight")
        self.v_beta = self.prior.cvar(self.beta)
        self.mu_objective = self.mu_nom if objective == "min_weight" else self.v_beta
        width = float(np.min(obj.extents))
        if width > hand.max_aperture:
            raise ValueError(
                f"object {obj.id!r} is {1000 * width:.0f} mm across at its narrowest, more than hand "
                f"{hand.name!r} can span ({1000 * hand.max_aperture:.0f} mm)"
            )
        super().__init__(hand, obj, convention, sdf_backend)
        #: the edge-margin rows of the NLP (:func:`problems.edges.edge_rows`; None: the check filters)
        self.edge_rows = edge_rows(obj, self.tip_positions, self.normals, [t.radius for t in hand.fingertips],
                                   self.edge_margin) \
            if self.edge_margin > 0 else None
        #: the centring cost of the min-weight phase (None when ``centroid_weight`` is 0)
        self.centroid_cost = centroid_cost(self, self.centroid_weight) if self.centroid_weight > 0 else None
        #: the sampler's approach axes (the object's principal axes), once per problem
        self.approach_axes = principal_axes(obj.mesh.vertices)
        others = [k for k, s in enumerate(hand.collision_shapes) if not s.is_fingertip]
        self.witness = WitnessSlots(hand, obj, self.shape_positions, self.shape_rotations, self.palm_shape_positions,
                                    self.palm_shape_rotations, OBJECT_SLOTS, PAIR_SLOTS,
                                    object_clearances(hand, others, self.d_min), self.self_margin,
                                    cutoff=0.02 + max(self.d_min, self.self_margin))
        #: the independent check's exact Coal distance (built once)
        self.check_distance = object_distance(hand, obj)
        self.compilations = 0
        self._compiled: dict[tuple[str, bool], CompiledNLP] = {}
        self._compiled_for: tuple[int, bool] = (self.revision, False)
        self._verbose = False

    @property
    def builtin_objective(self):
        """The min-weight phase's own objective: ``-m l`` plus the centring cost when
        ``centroid_weight`` is set (what :meth:`add_cost` adds to)."""
        base = super().builtin_objective
        cost = getattr(self, "centroid_cost", None)  # None until __init__ has set it
        return base if cost is None else base + cost

    # ------------------------------------------------------------------ compilation
    def compiled(self, phase: str, slots: bool = False) -> CompiledNLP:
        """The compiled NLP of ``phase`` (:mod:`problems.nlp`), built on first use and again only
        when the program (constraints, costs, objective, parameters) or the verbosity changed."""
        if self._compiled_for != (self.revision, self._verbose):
            self._compiled.clear()
            self._compiled_for = (self.revision, self._verbose)
        key = (phase, bool(slots))
        if key not in self._compiled:
            self._compiled[key] = compile_phase(
                self, phase, slots=bool(slots), witness=self.witness, d_pen=self.d_pen, l_target=self.l_target,
                table_height=self.table_height, self_margin=self.self_margin, d_min=self.d_min,
                ipopt_options=self.ipopt_options, pad_angle=self.pad_angle, edge=self.edge_rows,
                verbose=self._verbose)
            self.compilations += 1
        return self._compiled[key]

    def _phases(self) -> tuple[str, ...]:
        return ("min_weight", "l1") if self.objective == "risk_l1" and self.user_objective is None else ("min_weight",)

    def build(self) -> float:
        """Compile every program :meth:`solve` uses (once per problem and verbosity; :meth:`solve`
        calls it). Returns the seconds spent, 0.0 when everything was built already."""
        before = self.compilations
        t0 = time.perf_counter()
        for phase in self._phases():
            for slots in (False, True):
                self.compiled(phase, slots)
        return time.perf_counter() - t0 if self.compilations > before else 0.0

    def grasp_id(self, seed: int) -> str:
        """Id of the grasp seed ``seed`` gives: ``<hand>/<object id>/<objective>/seed-<seed>``."""
        return f"{self.hand.name}/{self.obj.id}/{self.objective}/seed-{seed}"

    # ------------------------------------------------------------------ solving
    def solve(self, seed: int = 0, max_attempts: int = 10, time_limit: float | None = None,
              verbose: bool = False, initial_guess: InitialGuess | Mapping[str, Any] | None = None,
              parameters: Mapping[str, Any] | Iterable[tuple[Any, Any]] | None = None) -> SynthesisResult:
        """Sample initial conditions and solve until a grasp passes every independent check.

        Parameters
        ----------
        seed : int
            Seeds the sampler (attempt ``k`` uses ``numpy.random.default_rng([seed, k])``): the same
            seed gives the same result.
        max_attempts : int
            Largest number of initial conditions.
        time_limit : float, optional
            Wall-clock budget (s) over the attempts, checked between attempts (the one-off
            compilation does not count).
        verbose : bool
            Print Ipopt's log.
        initial_guess : InitialGuess or mapping, optional
            Where the first attempt starts, on top of :meth:`set_initial`: a palm pose and joint
            angles (an :class:`~problems.samplers.InitialGuess`, or a grasp record), or a mapping of
            ``palm_position``, ``palm_quaternion``, ``q`` to values. The sampler fills the rest.
        parameters : mapping or pairs, optional
            Values of user parameters for this solve (name or symbol -> value), on top of
            :meth:`set_value`.

        Raises
        ------
        ValueError
            On bad arguments, or a user parameter without a value. A program that cannot be built
            returns the status ``"error"``.
        """
        max_attempts = check_int(max_attempts, "max_attempts", low=1)
        if time_limit is not None:
            time_limit = check_positive(time_limit, "time_limit", "s")
        seed = check_int(seed, "seed", low=0, high=2**32 - 1)  # numpy's seed words are unsigned 32-bit
        initial = self.initial_values(initial_guess)
        values = self.parameter_vector(parameters)
        self._verbose = bool(verbose)
        try:
            build_time = self.build()
        except Exception as exc:  # a problem that cannot be built is an error status, not a traceback
            return SynthesisResult("error", None, None, None, 0, 0, 0.0, (), seed,
                                   f"could not build the NLP: {type(exc).__name__}: {exc}")
        return run_attempts(self, seed, max_attempts, time_limit, initial, values, build_time)
