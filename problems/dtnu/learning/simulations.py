"""Training data by randomized simulations (thesis §6.2.5).

For a DTNU ``Γ`` the search develops the first d-OR node and its children
``ψ_1 ... ψ_n`` (schedule one controllable now, or wait), then explores each ``ψ_i``
up to ``nu`` times, each time within ``tau`` seconds and with the children of every
d-OR node below ``ψ_i`` in a new random order (:class:`RandomChildOrder`, seeded per
exploration).  A child settled either way stops its explorations: it is labelled 1
when the search found a strategy for it (the strategy is extracted and, by default,
replayed by the independent validator; its size and verdict are recorded) and 0 when
an exploration was complete without one (a proof over the whole subtree: no
undecided leaf, no budget cut).  A child whose every exploration ran out of time is
labelled 0 too: the thesis' assumption, acceptable because the learned order is a
heuristic and need not be admissible.  Only the root's labels are kept; sub-DTNUs are
not stored (the thesis found they bias the model).  Beyond the thesis,
``first_exploration="progress_first"`` runs each child's first exploration in the
search's own order, which settles far more children at a small ``tau``.

What "R-TDC" means here is the plain tree search of §6.2.2-§6.2.3 under the wait
rules: neither the strong-controllability shortcut nor the unit-wait widening of
:func:`~maneuver.problems.dtnu.solvers.rtdc.solve_rtdc` is used, as the labels describe
the tree the guided search walks.

:func:`generate_examples` runs one picklable job per DTNU index on an executor
(:mod:`maneuver.executors`) and appends each example to a
:mod:`~maneuver.problems.dtnu.learning.dataset` file as it finishes; DTNU ``i`` is
drawn from the stream ``(seed, i)``, so a resumed run skips the indices already in
the file and draws the same DTNUs for the others.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import random
import sys
import time
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from maneuver.budget import Budget, Deadline
from maneuver.executors import job_outputs
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.plugins.backends.temporal.model import DTN, DTNSolution
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnu
from maneuver.problems.dtnu.learning.dataset import (
    WAIT,
    ChildOutcome,
    Example,
    open_for_append,
)
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.solvers.extract import extract_strategy
from maneuver.problems.dtnu.solvers.ordering import (
    Action,
    DecisionView,
    NodeOrder,
    order_by_creation,
    order_progress_first,
)
from maneuver.problems.dtnu.solvers.state import CompiledDtnu, compile_dtnu
from maneuver.problems.dtnu.solvers.strong import check_strong
from maneuver.problems.dtnu.solvers.tree_search import D_OR, RtdcNode, RtdcTreeProblem
from maneuver.problems.dtnu.strategies.tree import StrategyNode
from maneuver.progress import Progress
from maneuver.protocols import Executor
from maneuver.search.and_or import AndOrOutcome, AndOrSearch, Expansion, Kind, SearchRecord, Truth

__all__ = ["RandomChildOrder", "SimulationJob", "dtnu_for_index", "generate_examples",
           "generation_parameters", "simulate_dtnu"]

#: Thesis §6.2.5: at most 25 explorations of each child, 3 s each.
THESIS_NU, THESIS_TAU = 25, 3.0
DEFAULT_NU, DEFAULT_TAU = 25, 3.0
#: Random realizations the validator replays for each strategy found (on top of its
#: extreme ones), and the seconds it may take: a label is a heuristic's target, so a
#: cheap check suffices.
VALIDATION_SAMPLES, VALIDATION_SECONDS = 20, 1.0
#: How the first exploration of a child orders d-OR children: ``"random"`` as every
#: other (thesis §6.2.5), or the search's ``"progress_first"`` order (beyond the thesis).
FIRST_EXPLORATIONS = ("random", "progress_first", "guided")
#: Guided d-OR levels when a trained MPNN orders the first exploration (MPNN-TS-X).
GUIDE_DEPTH = 15

LeafSolver = Callable[[DTN, Deadline | None], DTNSolution]


def _auto_leaf(dtn: DTN, deadline: Deadline | None = None) -> DTNSolution:
    """The ``dtn_auto`` backend's method (a module function, so jobs stay picklable)."""
    return solve_dtn(dtn, deadline, "auto")


def _stream(*parts: int) -> int:
    """A 64-bit seed for the stream named by ``parts`` (independent streams)."""
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1, np.uint64)[0])


class RandomChildOrder:
    """A child order that shuffles every d-OR node's children (§6.2.5), reproducibly:
    the same seed gives the same orders along the same (deterministic) search."""

    def __init__(self, seed: int) -> None:
        self.seed = seed

    def prepare(self, compiled: CompiledDtnu) -> NodeOrder:
        rng = random.Random(self.seed)

        def order(view: DecisionView) -> Sequence[Action]:
            actions = list(view.actions)
            rng.shuffle(actions)
            return actions

        return order


class _RootedAt:
    """The R-TDC search tree with ``start`` (a child of the root d-OR node) as root."""

    def __init__(self, tree: RtdcTreeProblem, start: RtdcNode) -> None:
        self.tree, self.start = tree, start

    def root(self) -> RtdcNode:
        return self.start

    def key(self, node: RtdcNode) -> Hashable | None:
        return self.tree.key(node)

    def expand(self, node: RtdcNode) -> Expansion[RtdcNode]:
        return self.tree.expand(node)


def _root_children(compiled: CompiledDtnu,
                   leaf_solver: LeafSolver) -> tuple[RtdcNode, RtdcNode, list[RtdcNode]] | None:
    """The root DTNU node, its d-OR node and the d-OR node's children in creation order
    (controllables by index, then WAIT); ``None`` when the root is a leaf."""
    tree = RtdcTreeProblem(compiled, leaf_solver, Budget().start(), order_by_creation)
    root = tree.root()
    expansion = tree.expand(root)
    if expansion.kind is Kind.LEAF:
        return None
    (d_or,) = list(expansion.children)
    assert d_or.label == D_OR
    return root, d_or, list(tree.expand(d_or).children)


def _action_name(compiled: CompiledDtnu, child: RtdcNode) -> str:
    return WAIT if child.scheduled is None else compiled.names[child.scheduled]


def _strategy(root: RtdcNode, d_or: RtdcNode, proof: SearchRecord[RtdcNode],
              compiled: CompiledDtnu) -> StrategyNode:
    """The whole DTNU's strategy that starts with the proven child: the child's proof
    under a root DTNU record and d-OR record that choose it."""
    d_or_record = SearchRecord(d_or, Kind.OR, D_OR, None, Truth.TRUE, witnesses=[proof])
    root_record = SearchRecord(root, Kind.PASS, root.label, None, Truth.TRUE,
                               witnesses=[d_or_record])
    return extract_strategy(root_record, compiled)


def _explore(compiled: CompiledDtnu, leaf_solver: LeafSolver, child: RtdcNode, tau: float,
             seed: int | None, node_limit: int | None,
             guide: Any = None) -> AndOrOutcome[RtdcNode]:
    """One exploration of ``child``: random d-OR orders from ``seed`` (``None``: the
    search's progress-first order, or the ``guide``'s when one is given)."""
    deadline = Budget(time_limit=tau, node_limit=node_limit).start()
    if seed is not None:
        order = RandomChildOrder(seed).prepare(compiled)
    elif guide is not None:
        order = guide.prepare(compiled)
    else:
        order = order_progress_first
    tree = RtdcTreeProblem(compiled, leaf_solver, deadline, order)
    return AndOrSearch(_RootedAt(tree, child)).run(deadline)


def simulate_dtnu(dtnu: DTNU, *, nu: int = DEFAULT_NU, tau: float = DEFAULT_TAU, seed: int,
                  index: int = 0, leaf_solver: LeafSolver = _auto_leaf,
                  validate: bool = True, node_limit: int | None = None,
                  first_exploration: str = "random", guide: Any = None) -> Example:
    """The training example of ``dtnu`` (see the module docstring).

    Exploration ``j`` of child ``k`` orders d-OR children with a random stream drawn
    from ``(seed, k, j)``, so the labels are the same for the same seed whenever no
    exploration is cut by ``tau``.  ``validate`` replays each strategy found with the
    independent validator (:data:`VALIDATION_SAMPLES` random realizations); a
    rejected one would be a search bug: it is recorded (``validated=False``) and the
    child counted as not settled (``timed_out``, label 0).  ``node_limit`` also cuts
    each exploration after that many search nodes (a budget that does not depend on
    the machine's speed: reproducible labels, and tests of the time-out path).

    ``first_exploration="progress_first"`` (beyond the thesis) runs the first
    exploration of each child in the search's own progress-first order
    (:func:`~maneuver.problems.dtnu.solvers.ordering.order_progress_first`) and only the
    others in random orders: a label is a proof whatever the order, so this changes
    only which children time out (labelled 0 by assumption), and far fewer do.
    ``first_exploration="guided"`` runs it in the order of ``guide``, a prepared-able
    child order (an MPNN trained on smaller DTNUs: incremental training, thesis §7.2
    future work 3); the others stay random.
    """
    if first_exploration not in FIRST_EXPLORATIONS:
        raise ValueError(f"first_exploration must be one of {', '.join(FIRST_EXPLORATIONS)}, "
                         f"got {first_exploration!r}")
    if not isinstance(nu, int) or isinstance(nu, bool) or nu < 1:
        raise ValueError(f"nu must be an integer >= 1, got {nu!r}")
    if not tau > 0:
        raise ValueError(f"tau must be > 0 seconds, got {tau!r}")
    started = time.perf_counter()
    compiled = compile_dtnu(dtnu)
    developed = _root_children(compiled, leaf_solver)
    outcomes: list[ChildOutcome] = []
    if developed is not None:
        root, d_or, children = developed
        for position, child in enumerate(children):
            outcomes.append(_settle_child(dtnu, compiled, leaf_solver, root, d_or, child,
                                          nu=nu, tau=tau, seed=_stream(seed, position),
                                          validate=validate, node_limit=node_limit,
                                          progress_first=first_exploration != "random",
                                          guide=guide if first_exploration == "guided"
                                          else None))
    labels = {o.action: o.label for o in outcomes if o.action != WAIT}
    wait_label = next((o.label for o in outcomes if o.action == WAIT), None)
    return Example(index=index, seed=seed, dtnu=dtnu, labels=labels, wait_label=wait_label,
                   outcomes=tuple(outcomes), nu=nu, tau=tau,
                   seconds=time.perf_counter() - started)


def _settle_child(dtnu: DTNU, compiled: CompiledDtnu, leaf_solver: LeafSolver,
                  root: RtdcNode, d_or: RtdcNode, child: RtdcNode, *, nu: int, tau: float,
                  seed: int, validate: bool, node_limit: int | None,
                  progress_first: bool, guide: Any = None) -> ChildOutcome:
    """Up to ``nu`` randomized explorations of one child, stopped once it is settled."""
    action = _action_name(compiled, child)
    nodes, begun = 0, time.perf_counter()
    for exploration in range(nu):
        random_seed = None if progress_first and exploration == 0 else _stream(seed, exploration)
        outcome = _explore(compiled, leaf_solver, child, tau, random_seed, node_limit,
                           guide=guide if exploration == 0 else None)
        nodes += outcome.nodes
        done = exploration + 1
        if outcome.truth is Truth.TRUE:
            strategy = _strategy(root, d_or, outcome.root, compiled)
            validated = None
            if validate:
                report = validate_strategy(
                    dtnu, strategy, samples=VALIDATION_SAMPLES,
                    deadline=Budget(time_limit=VALIDATION_SECONDS).start(), minimum=1)
                validated = not report.failures
            return ChildOutcome(action, "proved_true" if validated is not False
                                else "timed_out", done, nodes,
                                time.perf_counter() - begun, strategy.count(), validated)
        if outcome.proven:  # false, complete, no undecided leaf
            return ChildOutcome(action, "proved_false", done, nodes,
                                time.perf_counter() - begun)
    return ChildOutcome(action, "timed_out", nu, nodes, time.perf_counter() - begun)


# -- many DTNUs into a dataset ---------------------------------------------------------


#: Draws a dynamic-only index tries before it gives up (about 1 in 20 generated
#: DTNUs of the B2 sizes is not strongly controllable).
DYNAMIC_DRAWS = 2000
#: Seconds of the strong-controllability check per draw of a dynamic-only index.
DYNAMIC_STRONG_SECONDS = 10.0


def dtnu_for_index(seed: int, index: int, sizes: GeneratorConfig | None = None,
                   dynamic_only: bool = False) -> DTNU:
    """DTNU ``index`` of the run seeded ``seed``: always the same, whatever else ran.

    ``dynamic_only``: the first of the draws ``default_rng([seed, index, attempt])``
    that the exact strong-controllability check proves not strongly controllable
    (thesis §2.6): the DTNUs no fixed schedule solves, where the tree search, and so
    its guidance, is needed (§6.2.4).  A draw the check leaves undecided within
    :data:`DYNAMIC_STRONG_SECONDS` is skipped like a strong one."""
    if not dynamic_only:
        rng = np.random.default_rng([seed, index])
        return generate_dtnu(rng, sizes, name=f"sim-{seed}-{index}")
    for attempt in range(DYNAMIC_DRAWS):
        dtnu = generate_dtnu(np.random.default_rng([seed, index, attempt]), sizes,
                             name=f"sim-{seed}-{index}-{attempt}")
        outcome = check_strong(compile_dtnu(dtnu), _auto_leaf,
                               Budget(time_limit=DYNAMIC_STRONG_SECONDS).start())
        if outcome.status == "not_strong":
            return dtnu
    raise RuntimeError(f"no DTNU proven not strongly controllable in {DYNAMIC_DRAWS} draws "
                       f"of index {index} (sizes {sizes})")


def generation_parameters(*, seed: int, sizes: GeneratorConfig | None, nu: int,
                          tau: float, first_exploration: str = "random",
                          guide: str | None = None, guide_depth: int = GUIDE_DEPTH,
                          dynamic_only: bool = False) -> dict[str, Any]:
    """What the dataset's header records: a resume must use the same (a guide by its
    file's SHA-256, so that another model under the same name is refused)."""
    config = dataclasses.asdict(sizes or GeneratorConfig())
    parameters: dict[str, Any] = {"seed": seed, "sizes": config, "nu": nu, "tau": float(tau),
                                  "first_exploration": first_exploration}
    if dynamic_only:  # recorded only when set: headers of other runs stay as they were
        parameters["dynamic_only"] = True
    if guide is not None:
        digest = hashlib.sha256(Path(guide).read_bytes()).hexdigest()
        parameters["guide"] = {"checkpoint": str(guide), "sha256": digest,
                               "max_depth": guide_depth}
    return parameters


@functools.lru_cache(maxsize=4)
def guide_order(checkpoint: str, max_depth: int = GUIDE_DEPTH) -> Any:
    """The MPNN child order of a checkpoint, loaded once per process (workers too)."""
    from maneuver.plugins.learning.models import ModelOptions
    from maneuver.problems.dtnu.learning.mpnn_order import MpnnChildOrder, MpnnOrderOptions
    from maneuver.problems.dtnu.learning.networks import load_dtnu_model

    model = load_dtnu_model(ModelOptions(checkpoint=checkpoint))
    return MpnnChildOrder(MpnnOrderOptions(max_depth=max_depth, threads=1), model)


@dataclass(frozen=True)
class SimulationJob:
    """One picklable job: simulate DTNU ``index`` of the run ``seed``."""

    index: int
    seed: int
    sizes: GeneratorConfig
    nu: int
    tau: float
    validate: bool = True
    first_exploration: str = "random"
    guide: str | None = None
    guide_depth: int = GUIDE_DEPTH
    dynamic_only: bool = False


def run_job(job: SimulationJob) -> Example:
    """The example of one job (a module function: executors pickle it)."""
    dtnu = dtnu_for_index(job.seed, job.index, job.sizes, job.dynamic_only)
    guide = guide_order(job.guide, job.guide_depth) if job.guide is not None else None
    return simulate_dtnu(dtnu, nu=job.nu, tau=job.tau, seed=_stream(job.seed, job.index, 1),
                         index=job.index, validate=job.validate,
                         first_exploration=job.first_exploration, guide=guide)


@dataclass
class GenerationStats:
    """What a :func:`generate_examples` run added (``dtnus``) and what the file holds."""

    dtnus: int = 0            # simulated by this run
    skipped: int = 0          # indices already in the file
    total: int = 0            # examples in the file now
    labels: int = 0           # labelled children, this run
    ones: int = 0
    zeros: int = 0
    outcomes: dict[str, int] = dataclasses.field(default_factory=dict)
    seconds: float = 0.0

    @property
    def dtnus_per_hour(self) -> float:
        return 3600.0 * self.dtnus / self.seconds if self.seconds > 0 else 0.0

    def line(self) -> str:
        decided = ", ".join(f"{k} {v}" for k, v in sorted(self.outcomes.items()))
        return (f"{self.dtnus} DTNUs ({self.skipped} already there), {self.labels} labels "
                f"(1: {self.ones}, 0: {self.zeros}; {decided}), "
                f"{self.dtnus_per_hour:.0f} DTNUs/hour")

    def add(self, example: Example) -> None:
        self.dtnus += 1
        for outcome in example.outcomes:
            self.labels += 1
            self.ones += outcome.label
            self.zeros += 1 - outcome.label
            self.outcomes[outcome.outcome] = self.outcomes.get(outcome.outcome, 0) + 1


def generate_examples(count: int, *, out_path: str | Path, executor: Executor, seed: int = 0,
                      sizes: GeneratorConfig | None = None, nu: int = DEFAULT_NU,
                      tau: float = DEFAULT_TAU, validate: bool = True,
                      first_exploration: str = "random", guide: str | None = None,
                      guide_depth: int = GUIDE_DEPTH, dynamic_only: bool = False,
                      progress: bool | TextIO = True) -> GenerationStats:
    """Make the dataset ``out_path`` hold the examples of DTNU indices ``0 .. count-1``.

    ``dynamic_only``: each index simulates a DTNU proven not strongly controllable
    (:func:`dtnu_for_index`).  Indices already in the file are skipped (the file must
    have been generated with the same ``seed``, ``sizes``, ``nu``, ``tau``,
    ``first_exploration`` and ``dynamic_only`` (see
    :func:`simulate_dtnu`); see
    :func:`~maneuver.problems.dtnu.learning.dataset.open_for_append`); the others run
    as :class:`SimulationJob` s on ``executor`` and each example is appended, flushed
    and synced as soon as its job returns, so an interruption loses only the jobs in
    flight.  ``progress``: a progress line on stderr (or on the stream given): DTNUs
    done, labels by value and outcome, DTNUs per hour (build the executor with
    ``progress=False``, as :func:`maneuver.executors.build_executor`'s ``defaults``
    allow, to avoid a second line).

    Cost: a child that no exploration settles costs ``nu * tau`` seconds, so a DTNU
    with ``n`` controllables costs up to ``(n + 1) * nu * tau`` on one worker; jobs are
    independent, so a Dask cluster of ``w`` workers yields about ``w`` times the
    DTNUs per hour of one.
    """
    if not isinstance(count, int) or isinstance(count, bool) or count < 0:
        raise ValueError(f"count must be an integer >= 0, got {count!r}")
    config = sizes or GeneratorConfig()
    if first_exploration not in FIRST_EXPLORATIONS:
        raise ValueError(f"first_exploration must be one of {', '.join(FIRST_EXPLORATIONS)}, "
                         f"got {first_exploration!r}")
    if (first_exploration == "guided") != (guide is not None):
        raise ValueError("first_exploration='guided' needs a guide checkpoint, and a guide "
                         "needs first_exploration='guided'")
    if guide is not None:
        guide_order(str(guide), guide_depth)  # a bad checkpoint fails before any work
    parameters = generation_parameters(seed=seed, sizes=config, nu=nu, tau=tau,
                                       first_exploration=first_exploration,
                                       guide=None if guide is None else str(guide),
                                       guide_depth=guide_depth, dynamic_only=dynamic_only)
    existing, writer = open_for_append(out_path, parameters)
    done = existing.indices()
    jobs = [SimulationJob(i, seed, config, nu, float(tau), validate, first_exploration,
                          None if guide is None else str(guide), guide_depth, dynamic_only)
            for i in range(count) if i not in done]
    stats = GenerationStats(skipped=count - len(jobs), total=len(existing.examples))
    stream = progress if not isinstance(progress, bool) else sys.stderr
    line = Progress(len(jobs), "simulations", stream=stream, enabled=progress is not False)
    started = time.perf_counter()
    with writer, line, job_outputs(executor, run_job, jobs, label="simulations") as outputs:
        try:
            for _, example in outputs:
                writer.append([example])
                stats.add(example)
                stats.total += 1
                stats.seconds = time.perf_counter() - started
                line.advance(note=stats.line())
        finally:
            stats.seconds = time.perf_counter() - started
    return stats
