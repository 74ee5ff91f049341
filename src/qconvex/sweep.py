"""Sweeps for studies: one design per combination of parameters, as a tidy table.

A :class:`SweepSpec` names the problems and the axes to sweep.

Problems
    Built-in case names (their problem (29) is built for each q), problem objects
    (:class:`~qconvex.InnerLoopProblem`, :class:`~qconvex.ClosedLoopProblem`,
    :class:`~qconvex.sampled.SampledProblem`), or *problem factories*: functions of
    named parameters returning one of these, e.g. ``def joint(corner, q): ...``.  A
    factory's parameter named ``q`` or ``internal_model_order`` receives the row's q;
    its other parameters are the sweep's parameter axes (``parameters=``), or keep
    their defaults.  Several problems may be given (a list, or a mapping from name to
    problem); each row names its problem.
Axes
    methods (case-insensitive), internal-model orders q, orders n (as n - k - q),
    relative degrees k (default: the case's k, or the smallest k the problem admits),
    route options (``options=``) and factory parameters (``parameters=``).

The combinations are the Cartesian product of the axes, restricted per method to the
options its route accepts and the structures it fits (classical filters only
n = k + q), and per factory to the parameters it takes.  An axis that no method or
factory takes is a spec error (with the nearest valid name), not a silent no-op.
Every combination gives exactly one :class:`SweepRow`; a failed design is a row with
the error's type and message and NaN figures (so averages skip it), never a lost run.

Runs are independent and go to worker processes on the local cores (with BLAS
limited to one thread per process through threadpoolctl, so that the processes do
not contend for the cores), or to a Dask cluster when a ``dask.distributed.Client``
is passed.  With ``store=`` every row is appended to a JSON-lines file as soon as it
finishes; a sweep given a store that already holds rows skips the combinations
done (matched by problem name, parameters, method, structure, options and time
limit) and runs only the rest, so an interrupted study resumes where it stopped.
Designs are deterministic, so the same sweep gives the same table (wall time aside).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problems (29) and (20), structure (2).
"""

from __future__ import annotations

import csv
import dataclasses
import inspect
import io
import itertools
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from .errors import InvalidSpecError, MissingDependencyError, QconvexError, did_you_mean
from .progress import ProgressBar
from .spec import read_toml, require
from .structure import Structure
from .workers import run_in_pool, single_blas_thread, worker_count

__all__ = ["SweepSpec", "SweepJob", "SweepRow", "SweepTable", "SweepStore", "sweep", "sweep_jobs",
           "run_job", "sweep_spec_from_mapping", "load_sweep_spec", "FACTORY_Q_NAMES"]

#: Parameter names through which a problem factory receives the row's q.
FACTORY_Q_NAMES = ("q", "internal_model_order")
#: Characters of an error message kept in the Markdown table's footnotes.
ERROR_NOTE_LENGTH = 160
#: Problem kinds as they appear in the table.
KIND_INNER, KIND_CLOSED, KIND_SAMPLED = "(29)", "(20)", "(29) sampled"

ProblemLike = Any  # a case name, a problem object or a problem factory


@dataclass(frozen=True)
class SweepSpec:
    """The problems and axes of a sweep.

    Parameters
    ----------
    problems : str, problem, callable, or a sequence or mapping of them
        Built-in case names (:data:`qconvex.cases.CASE_NAMES`), problem objects
        (InnerLoopProblem, ClosedLoopProblem, SampledProblem) or problem factories
        (functions of named parameters returning a problem; see the module notes); any
        other problem type :func:`qconvex.design` accepts (PlantSetProblem) works too.
        A mapping gives the names shown in the table; otherwise a case is named by
        itself, a factory by its ``__name__`` and an object by its type and position.
    methods : tuple of str
        Design methods (case-insensitive).
    internal_model_orders : tuple of int
        Values of q.
    extra_orders : tuple of int
        Values of n - k - q (classical methods take only 0).
    relative_degrees : tuple of int, optional
        Values of k; default per problem: the case's k, else the smallest k the
        problem admits (the growth of W_TD, the relative degree of Pn; at least 1).
    options : mapping of str to tuple
        Route option axes, e.g. ``{"scan_points": (21, 41)}``.
    time_limit : float
        Seconds per design (passed to every route).
    parameters : mapping of str to tuple
        Parameter axes of the problem factories, e.g. ``{"corner": (50.0, 100.0)}``.

    Examples
    --------
    >>> spec = SweepSpec("two_inertia_joint", ("binomial",), (0, 1))
    >>> [job.internal_model_order for job in sweep_jobs(spec)]
    [0, 1]
    """

    problems: ProblemLike
    methods: tuple[str, ...]
    internal_model_orders: tuple[int, ...] = (0,)
    extra_orders: tuple[int, ...] = (0,)
    relative_degrees: tuple[int, ...] | None = None
    options: Mapping[str, tuple] = field(default_factory=dict)
    time_limit: float = 60.0
    parameters: Mapping[str, tuple] = field(default_factory=dict)


@dataclass(frozen=True)
class ProblemSource:
    """One entry of a spec's problems, resolved: its name and how to build it.

    Attributes
    ----------
    name : str
        Name in the table.
    value : object
        The case name, problem object or factory.
    kind : str
        "case", "object" or "factory".
    parameters : tuple of str
        The factory's parameters other than q (empty otherwise).
    required : tuple of str
        Those without a default value.
    q_parameter : str or None
        The factory's parameter that receives q.
    """

    name: str
    value: Any
    kind: str
    parameters: tuple[str, ...] = ()
    required: tuple[str, ...] = ()
    q_parameter: str | None = None

    def build(self, internal_model_order: int, parameters: Mapping[str, Any]) -> Any:
        """The problem for q and the row's parameter values."""
        if self.kind == "case":
            from .cases import load_case

            return load_case(self.value).inner_loop_problem(internal_model_order)
        if self.kind == "object":
            return self.value
        arguments = dict(parameters)
        if self.q_parameter is not None:
            arguments[self.q_parameter] = internal_model_order
        return self.value(**arguments)

    def default_relative_degree(self, problem: Any) -> int:
        """The smallest admissible k of the built problem (the case's own k)."""
        if self.kind == "case":
            from .cases import load_case

            return load_case(self.value).relative_degree
        return smallest_relative_degree(problem)


def smallest_relative_degree(problem: Any) -> int:
    """The smallest k a problem admits: the growth of W_TD (W_TD Q proper) and the
    relative degree of Pn (Pn^-1 Q proper), at least 1.

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, integral_weight, makeweight
    >>> smallest_relative_degree(InnerLoopProblem(integral_weight(0), makeweight(0.01, 100.0, 4.0)))
    1
    """
    degree = 1
    robustness = getattr(problem, "robustness", None)
    degree = max(degree, int(getattr(robustness, "excess", 0) or 0))
    degree = max(degree, int(getattr(problem, "nominal_relative_degree", 0) or 0))
    return degree


def _problem_types() -> tuple[type, ...]:
    import qconvex.closed_loop  # noqa: F401 - registers its problem types
    import qconvex.sampled  # noqa: F401
    from .pipeline import problem_types

    return problem_types()


def problem_kind(problem: Any) -> str:
    """"(29)", "(20)" or "(29) sampled": the problem a row's gamma is of (for another
    registered problem type, its class name)."""
    from .closed_loop import ClosedLoopProblem
    from .problem import InnerLoopProblem
    from .sampled import SampledProblem

    if isinstance(problem, ClosedLoopProblem):
        return KIND_CLOSED
    if isinstance(problem, SampledProblem):
        return KIND_SAMPLED
    if isinstance(problem, InnerLoopProblem):
        return KIND_INNER
    return type(problem).__name__


def problem_sources(problems: ProblemLike) -> tuple[ProblemSource, ...]:
    """Resolve a spec's ``problems`` into named sources (see :class:`SweepSpec`).

    Raises
    ------
    InvalidSpecError
        For an unknown case name (with the nearest one), an entry that is no problem,
        case or callable, or two problems with the same name.
    """
    from .cases import CASE_NAMES

    if isinstance(problems, Mapping):
        entries = [(str(name), value) for name, value in problems.items()]
    elif isinstance(problems, (str, bytes)) or callable(problems) \
            or isinstance(problems, _problem_types()):
        entries = [(None, problems)]
    else:
        entries = [(None, value) for value in problems]
    if not entries:
        raise InvalidSpecError("problems is empty: give a case name, a problem or a problem factory")
    sources = []
    for position, (name, value) in enumerate(entries):
        if isinstance(value, str):
            if value not in CASE_NAMES:
                raise InvalidSpecError(f"problem {value!r} is not a built-in case"
                                       f"{did_you_mean(value, CASE_NAMES)}; choose one of {CASE_NAMES}, "
                                       "or give a problem object or a problem factory")
            sources.append(ProblemSource(name or value, value, "case"))
        elif isinstance(value, _problem_types()):
            sources.append(ProblemSource(name or f"{type(value).__name__}[{position}]", value, "object"))
        elif callable(value):
            sources.append(_factory_source(name or getattr(value, "__name__", f"factory[{position}]"), value))
        else:
            raise InvalidSpecError(
                f"problem {value!r} (entry {position}) is not a case name, an InnerLoopProblem, "
                "ClosedLoopProblem or SampledProblem, or a function returning one")
    names = [source.name for source in sources]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise InvalidSpecError(f"problems named {duplicates} more than once: give a mapping "
                               "{name: problem} to name them apart")
    return tuple(sources)


def _factory_source(name: str, factory: Callable[..., Any]) -> ProblemSource:
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError) as error:
        raise InvalidSpecError(f"problem factory {name!r}: its signature cannot be read ({error})") from error
    parameters, required, q_parameter = [], [], None
    for parameter in signature.parameters.values():
        if parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD):
            continue
        if parameter.name in FACTORY_Q_NAMES and q_parameter is None:
            q_parameter = parameter.name
            continue
        parameters.append(parameter.name)
        if parameter.default is parameter.empty:
            required.append(parameter.name)
    return ProblemSource(name, factory, "factory", tuple(parameters), tuple(required), q_parameter)


@dataclass(frozen=True)
class SweepJob:
    """One combination: everything needed to run one design in any process.

    ``relative_degree`` None means the problem's default (resolved where the job
    runs, so that a factory is called only there); ``order`` is then None too and
    ``extra_order`` fixes n = k + q + extra_order.
    """

    index: int
    problem: str
    source: ProblemSource = field(repr=False)
    parameters: tuple[tuple[str, Any], ...]
    method: str
    extra_order: int
    relative_degree: int | None
    internal_model_order: int
    options: tuple[tuple[str, Any], ...]
    time_limit: float

    @property
    def order(self) -> int | None:
        """n, when k is fixed by the spec."""
        if self.relative_degree is None:
            return None
        return self.relative_degree + self.internal_model_order + self.extra_order

    @property
    def key(self) -> str:
        """The identity of the combination in a store (JSON text)."""
        from .jsonable import to_jsonable

        return json.dumps(to_jsonable({
            "problem": self.problem, "parameters": dict(self.parameters), "method": self.method,
            "extra_order": self.extra_order, "relative_degree": self.relative_degree,
            "internal_model_order": self.internal_model_order, "options": dict(self.options),
            "time_limit": self.time_limit,
        }), sort_keys=True)


@dataclass(frozen=True)
class SweepRow:
    """One row of the tidy table: the job's parameters and the design's results.

    ``gamma`` is the verified gamma of the row's problem ((29), or (20) for a
    closed-loop problem, ``kind`` says which); ``robustness_norm`` its robustness row
    (||W_TD Q||_inf, or ||W_T T||_inf of (16)).  A failed run has NaN figures and
    its ``error`` holds the exception type and message.  ``claimed_gamma`` (the
    solver's own figure) is None for a method that claims none (the classical
    filters).  ``order`` is the requested
    n, ``result_order`` the order of the returned filter (the full-order hinf filter
    exceeds n).
    """

    index: int
    problem: str
    kind: str
    parameters: tuple[tuple[str, Any], ...]
    method: str
    order: int
    relative_degree: int
    internal_model_order: int
    options: tuple[tuple[str, Any], ...]
    gamma: float
    claimed_gamma: float | None
    robustness_norm: float
    result_order: float
    status: str
    n_solves: int
    wall_time: float
    error: str = ""
    warnings: int = 0
    key: str = field(default="", repr=False, compare=False)

    @property
    def succeeded(self) -> bool:
        """A verified filter was designed."""
        return not self.error

    def record(self) -> dict[str, Any]:
        """The row as a dict of plain values (for the store)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_record(cls, record: Mapping[str, Any], index: int) -> "SweepRow":
        """A row from :meth:`record` (as read back from a store), renumbered."""
        values = {f.name: record[f.name] for f in dataclasses.fields(cls) if f.name in record}
        for name in ("parameters", "options"):
            values[name] = tuple(tuple(pair) for pair in values.get(name, ()))
        for name in ("gamma", "robustness_norm", "result_order"):
            value = values.get(name)
            values[name] = math.nan if value is None else float(value)
        if values.get("claimed_gamma") is None and not values.get("error"):
            values["claimed_gamma"] = None
        elif values.get("claimed_gamma") is None:
            values["claimed_gamma"] = math.nan
        values["index"] = index
        return cls(**values)


def _nan(value: float | None) -> float:
    return math.nan if value is None else float(value)


def sweep_jobs(spec: SweepSpec) -> list[SweepJob]:
    """The combinations of a spec, in a deterministic order (see the module notes).

    Raises
    ------
    InvalidSpecError
        For an unknown method, case or problem entry, an option axis no method takes,
        a parameter axis no factory takes, a factory parameter without a value, or a
        bad time limit (each with the nearest valid name where there is one).
    """
    from .limits import check_time_limit
    from .pipeline import ROUTES, available_methods

    methods = []
    for method in spec.methods:
        name = method.strip().lower() if isinstance(method, str) else method
        if name not in ROUTES:
            raise InvalidSpecError(f"unknown method(s) {[method]}{did_you_mean(method, ROUTES)}; "
                                   f"expected some of {available_methods()}")
        methods.append(name)
    try:
        time_limit = check_time_limit(spec.time_limit)
    except QconvexError as error:
        raise InvalidSpecError(f"field 'time_limit': {error}") from error
    sources = problem_sources(spec.problems)
    accepted_options = {method: _route_options(ROUTES[method]) for method in methods}
    every_option = sorted(set().union(*accepted_options.values()))
    for name in spec.options:
        if name not in every_option:
            raise InvalidSpecError(
                f"option axis {name!r} is taken by none of the methods {methods}"
                f"{did_you_mean(name, every_option)}; their options: {every_option}")
    every_parameter = sorted({p for source in sources for p in source.parameters})
    for name in spec.parameters:
        if name not in every_parameter:
            raise InvalidSpecError(
                f"parameter axis {name!r} is taken by no problem factory"
                f"{did_you_mean(name, every_parameter)}"
                + (f"; their parameters: {every_parameter}" if every_parameter else
                   "; parameters= are the named arguments of problem factories"))
    for source in sources:
        missing = [p for p in source.required if p not in spec.parameters]
        if missing:
            raise InvalidSpecError(
                f"problem factory {source.name!r} needs parameter(s) {missing}: give "
                f"parameters={{{missing[0]!r}: (...)}} or a default value in the function")
    for name, values in {**spec.options, **spec.parameters}.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Iterable) or not tuple(values):
            raise InvalidSpecError(f"axis {name!r} = {values!r}: expected a non-empty sequence of values")
    option_names = sorted(spec.options)
    jobs: list[SweepJob] = []
    for source in sources:
        parameter_names = [p for p in sorted(spec.parameters) if p in source.parameters]
        parameter_values = list(itertools.product(*(tuple(spec.parameters[p]) for p in parameter_names)))
        degrees: Sequence[int | None] = spec.relative_degrees or (None,)
        if source.kind == "case" and spec.relative_degrees is None:
            from .cases import load_case

            degrees = (load_case(source.value).relative_degree,)
        for parameters in parameter_values:
            for method in methods:
                route = ROUTES[method]
                names = [name for name in option_names if name in accepted_options[method]]
                extras = (0,) if route.requires_classical_structure else spec.extra_orders
                for k, q, extra in itertools.product(degrees, spec.internal_model_orders, extras):
                    for values in itertools.product(*(tuple(spec.options[name]) for name in names)):
                        jobs.append(SweepJob(
                            index=len(jobs), problem=source.name, source=source,
                            parameters=tuple(zip(parameter_names, parameters)), method=method,
                            extra_order=extra, relative_degree=k, internal_model_order=q,
                            options=tuple(zip(names, values)), time_limit=time_limit,
                        ))
    return jobs


def _route_options(route: type) -> set[str]:
    # options under an old name (e.g. the SOCP's formulation=, now cone_form=) are
    # passed on too: make_route maps them, with a DeprecationWarning
    return {f.name for f in dataclasses.fields(route) if f.init} | set(route.renamed_options)


def run_job(job: SweepJob) -> SweepRow:
    """Build the problem, run one design and turn its outcome (or error) into a row.

    Never raises for an error of the problem factory, of qconvex or of the route's
    options: those become a row with NaN figures and the error's text.
    KeyboardInterrupt and SystemExit pass (an interrupted sweep stops).
    """
    from .pipeline import design

    start = time.perf_counter()
    k, q = job.relative_degree, job.internal_model_order
    order = job.order
    base = dict(index=job.index, problem=job.problem, parameters=job.parameters, method=job.method,
                internal_model_order=q, options=job.options, key=job.key)
    kind = KIND_INNER
    try:
        problem = job.source.build(q, dict(job.parameters))
        kind = problem_kind(problem)
        if k is None:
            k = job.source.default_relative_degree(problem)
            order = k + q + job.extra_order
        structure = Structure(order, k, q)
        result = design(problem, structure, method=job.method, time_limit=job.time_limit,
                        **dict(job.options))
    except Exception as error:  # noqa: BLE001 - a study never loses a run
        status = getattr(getattr(error, "status", None), "value", None) or _error_status(error)
        statistics = getattr(error, "statistics", None)
        return SweepRow(**base, kind=kind, order=order if order is not None else -1,
                        relative_degree=k if k is not None else -1,
                        gamma=math.nan, claimed_gamma=math.nan, robustness_norm=math.nan,
                        result_order=math.nan, status=status,
                        n_solves=getattr(statistics, "n_solves", 0),
                        wall_time=time.perf_counter() - start,
                        error=f"{type(error).__name__}: {error}",
                        warnings=len(getattr(statistics, "warnings", ()) or ()))
    norm = getattr(result, "robustness_norm", None)
    if kind != KIND_INNER and kind != KIND_SAMPLED:
        norm = getattr(result, "robust_stability_norm", None)
        if isinstance(norm, tuple):  # one per plant of a plant set: the largest
            norm = max(norm) if norm else None
    statistics = result.statistics
    return SweepRow(
        **base, kind=kind, order=order, relative_degree=k, gamma=result.gamma,
        claimed_gamma=getattr(result, "claimed_gamma", None), robustness_norm=_nan(norm),
        result_order=float(getattr(result, "structure", Structure(order, k, q)).order),
        status=statistics.status.value, n_solves=statistics.n_solves,
        wall_time=statistics.wall_time, warnings=len(getattr(statistics, "warnings", ())),
    )


def _error_status(error: BaseException) -> str:
    """The status of a row whose design raised ``error`` without a status of its own."""
    from .errors import InfeasibleError, SolverError, TimeLimitError

    for kind, status in ((InfeasibleError, "infeasible"), (TimeLimitError, "time_limit"),
                         (SolverError, "solver_failed")):
        if isinstance(error, kind):
            return status
    return "error"


def run_job_limited(job: SweepJob) -> SweepRow:
    """:func:`run_job` with BLAS limited to one thread (for Dask workers)."""
    with single_blas_thread():
        return run_job(job)


class SweepStore:
    """A JSON-lines file of finished rows: appended as rows finish, read to resume.

    Parameters
    ----------
    path : str or Path
        The file (created on the first row; its folder must exist).

    Notes
    -----
    One line per row (:meth:`SweepRow.record`, NaN written as null).  A line cut by
    an interruption (the last one) is ignored on reading; its combination runs
    again.  Rows are matched to a spec by :attr:`SweepJob.key`; rows of other specs
    in the same file are kept but not shown.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def done(self) -> dict[str, dict[str, Any]]:
        """The stored records by job key (the last one of a key wins)."""
        from .jsonable import from_jsonable

        records: dict[str, dict[str, Any]] = {}
        if not self.path.exists():
            return records
        with open(self.path, encoding="utf-8") as handle:
            for line in handle:
                try:
                    record = from_jsonable(json.loads(line))
                except json.JSONDecodeError:
                    continue  # a line cut by an interruption
                if isinstance(record, dict) and record.get("key"):
                    records[record["key"]] = record
        return records

    def append(self, row: SweepRow) -> None:
        """Write one row and flush it to disk."""
        from .jsonable import to_jsonable

        record = to_jsonable(row.record())
        for name in ("gamma", "claimed_gamma", "robustness_norm", "result_order"):
            if record[name] == "nan":
                record[name] = None
        with open(self.path, "a", encoding="utf-8") as handle:
            handle.write(json.dumps(record, allow_nan=False) + "\n")
            handle.flush()
            os.fsync(handle.fileno())


@dataclass(frozen=True)
class SweepTable:
    """The rows of a sweep, in combination order, with tidy exports.

    Attributes
    ----------
    rows : tuple of SweepRow
    resumed : int
        Rows read from the store instead of run.
    """

    rows: tuple[SweepRow, ...]
    resumed: int = field(default=0, compare=False)

    @property
    def option_names(self) -> tuple[str, ...]:
        """Every option swept in any row, sorted."""
        return tuple(sorted({name for row in self.rows for name, _ in row.options}))

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Every factory parameter swept in any row, sorted."""
        return tuple(sorted({name for row in self.rows for name, _ in row.parameters}))

    def records(self, include_time: bool = True) -> list[dict[str, Any]]:
        """One flat dict per row; each parameter and option is its own column
        (``parameter.NAME``, ``option.NAME``; None where it does not apply)."""
        options, parameters = self.option_names, self.parameter_names
        records = []
        for row in self.rows:
            record = {f.name: getattr(row, f.name) for f in dataclasses.fields(row)
                      if f.name not in ("options", "parameters", "key")}
            given = dict(row.parameters)
            record.update({f"parameter.{name}": given.get(name) for name in parameters})
            given = dict(row.options)
            record.update({f"option.{name}": given.get(name) for name in options})
            if not include_time:
                record.pop("wall_time")
            records.append(record)
        return records

    def to_csv(self, path: str | None = None) -> str:
        """CSV text (written to ``path`` when given); NaN for the figures of failed rows."""
        records = self.records()
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(records[0]) if records else [])
        writer.writeheader()
        writer.writerows(records)
        return _written(buffer.getvalue(), path)

    def to_json(self, path: str | None = None) -> str:
        """JSON text (a list of records, NaN as null; written to ``path`` when given)."""
        from .jsonable import to_jsonable

        records = to_jsonable(self.records())
        for record in records:
            for name, value in record.items():
                if value == "nan":
                    record[name] = None
        return _written(json.dumps(records, indent=2, allow_nan=False), path)

    def to_markdown(self) -> str:
        """A Markdown table of the main columns, with footnotes (errors, n/a, hinf)."""
        kinds = {row.kind for row in self.rows}
        norm_label = {KIND_CLOSED: "‖W_T T‖"}.get(next(iter(kinds)), "‖W_TD Q‖") if len(kinds) == 1 \
            else "‖robust row‖ ¹"
        show_problem = len({row.problem for row in self.rows}) > 1 or len(kinds) > 1
        header = ["#", *(["problem"] if show_problem else []), *(["gamma of"] if len(kinds) > 1 else []),
                  *self.parameter_names,
                  "method", "n", "k", "q", *self.option_names, "gamma", norm_label, "status", "time [s]"]
        notes: list[str] = []
        if len(kinds) > 1:
            notes.append("¹ ||W_TD Q||_inf for the rows of (29), ||W_T T||_inf of (16) for (20).")
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for row in self.rows:
            options, parameters = dict(row.options), dict(row.parameters)
            order = str(row.order)
            if row.succeeded and math.isfinite(row.result_order) and int(row.result_order) != row.order:
                order = f"{int(row.result_order)} (asked {row.order})"
            if row.succeeded:
                status, gamma = row.status, f"{row.gamma:.5g}"
                norm = f"{row.robustness_norm:.4f}" if math.isfinite(row.robustness_norm) else "n/a"
            else:
                marker = f"e{len([n for n in notes if n.startswith('e')]) + 1}"
                status, gamma, norm = f"failed [{marker}]", "n/a", "n/a"
                notes.append(f"{marker} row {row.index}: {row.error[:ERROR_NOTE_LENGTH]}")
            cells = [str(row.index), *([row.problem] if show_problem else []),
                     *([row.kind] if len(kinds) > 1 else []),
                     *(_value(parameters.get(n, "")) for n in self.parameter_names),
                     row.method, order, str(row.relative_degree), str(row.internal_model_order),
                     *(_value(options.get(n, "")) for n in self.option_names),
                     gamma, norm, status, f"{row.wall_time:.3f}"]
            lines.append("| " + " | ".join(cells) + " |")
        notes += self.order_notes()
        if any(not row.succeeded for row in self.rows):
            notes.append("Failed rows have NaN figures in the CSV/JSON/DataFrame exports.")
        return "\n".join(lines + ([""] + notes if notes else []))

    def order_notes(self) -> list[str]:
        """Notes where the reduced H-infinity filter gets worse as n grows, and why."""
        groups: dict[tuple, list[SweepRow]] = {}
        for row in self.rows:
            if row.method == "hinf" and dict(row.options).get("reduce_order") and row.succeeded:
                key = (row.problem, row.parameters, row.relative_degree, row.internal_model_order,
                       tuple(o for o in row.options))
                groups.setdefault(key, []).append(row)
        notes = []
        for (problem, _, k, q, _), rows in groups.items():
            rows = sorted(rows, key=lambda r: r.order)
            falls = [(a, b) for a, b in zip(rows, rows[1:]) if b.order > a.order and b.gamma < a.gamma]
            for a, b in falls:
                notes.append(
                    f"hinf reduced, {problem} k = {k}, q = {q}: gamma falls from {a.gamma:.4g} at "
                    f"n = {a.order} to {b.gamma:.4g} at n = {b.order}.  The reduction truncates "
                    "the full-order H-infinity filter and refits its numerator; it does not "
                    "maximise gamma at order n, so a larger n need not help.  method='socp' "
                    "(whose default poles start from this reduced filter and keep only "
                    "improvements) optimises the filter at each n.")
        return notes

    def to_dataframe(self):
        """The records as a pandas DataFrame (NaN for the figures of failed rows).

        Raises
        ------
        MissingDependencyError
            When pandas is not installed (``pip install 'qconvex[tables]'``).
        """
        try:
            import pandas
        except ImportError as error:
            raise MissingDependencyError(
                "SweepTable.to_dataframe needs pandas, which is not installed: "
                "pip install 'qconvex[tables]' (or pip install pandas); to_csv, to_json "
                "and records() need nothing extra") from error
        return pandas.DataFrame.from_records(self.records())


def _value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def _written(text: str, path: str | None) -> str:
    if path is not None:
        with open(path, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
    return text


def sweep(
    spec: SweepSpec,
    *,
    client: Any = None,
    max_workers: int | None = None,
    parallel: bool = True,
    store: str | Path | None = None,
    progress: bool | None = None,
) -> SweepTable:
    """Run every combination of a sweep and return the tidy table.

    Parameters
    ----------
    spec : SweepSpec
        The problems and axes.
    client : dask.distributed.Client, optional
        Run on this Dask cluster instead of local processes.
    max_workers : int, optional
        Local worker processes (default: the number of cores).
    parallel : bool, optional
        False runs every job in this process (no pool).
    store : str or Path, optional
        JSON-lines file: rows are appended as they finish, and rows already in it
        are not run again (resume an interrupted sweep by calling it again).
    progress : bool, optional
        Draw a progress bar on stderr (default: only when stderr is a terminal).

    Returns
    -------
    SweepTable
        One row per combination, in combination order (``resumed`` counts the rows
        taken from the store).

    Raises
    ------
    InvalidSpecError
        For a malformed spec (:func:`sweep_jobs`), before any design runs.
    InvalidOptionError
        For ``max_workers`` below 1.
    KeyboardInterrupt
        When interrupted; the rows finished so far are in the store.

    Examples
    --------
    >>> table = sweep(SweepSpec("two_inertia_joint", ("binomial",), (0, 1)), parallel=False)
    >>> len(table.rows)
    2
    """
    workers = worker_count(max_workers)
    jobs = sweep_jobs(spec)
    sink = SweepStore(store) if store is not None else None
    done = sink.done() if sink is not None else {}
    rows: dict[int, SweepRow] = {}
    for job in jobs:
        if job.key in done:
            rows[job.index] = SweepRow.from_record(done[job.key], job.index)
    resumed = len(rows)
    pending = [job for job in jobs if job.index not in rows]
    with ProgressBar(len(jobs), "sweep", enabled=progress, initial=resumed) as bar:
        def finished(row: SweepRow) -> None:
            rows[row.index] = row
            if sink is not None:
                sink.append(row)
            bar.update(f"{row.problem} {row.method} n={row.order} q={row.internal_model_order}")

        if client is not None:
            _run_dask(client, pending, finished)
        elif not parallel or len(pending) <= 1:
            for job in pending:
                finished(run_job(job))
        else:
            _run_local(pending, workers, finished)
    return SweepTable(tuple(rows[index] for index in sorted(rows)), resumed=resumed)


def _run_local(jobs: Sequence[SweepJob], workers: int, finished: Callable[[SweepRow], None]) -> None:
    run_in_pool(run_job, jobs, workers, lambda _, row: finished(row))


def _run_dask(client: Any, jobs: Sequence[SweepJob], finished: Callable[[SweepRow], None]) -> None:
    from dask.distributed import as_completed

    futures = client.map(run_job_limited, list(jobs), pure=False)
    try:
        for future in as_completed(futures):
            finished(future.result())
    except BaseException:
        client.cancel(futures)
        raise


def _int_list(data: Mapping[str, Any], key: str, default: Sequence[int] | None) -> tuple[int, ...] | None:
    if key not in data:
        return None if default is None else tuple(default)
    values = data[key]
    if not isinstance(values, list) or not values or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in values):
        raise InvalidSpecError(f"field '{key}' = {values!r}: expected a non-empty list of integers")
    return tuple(values)


#: Top-level fields of a TOML sweep spec besides those of SweepSpec.
_TOML_FIELDS = ("case", "cases", "output")


def sweep_spec_from_mapping(data: Mapping[str, Any]) -> SweepSpec:
    """Validate a parsed TOML mapping into a SweepSpec.

    The problems are built-in cases: ``case = "name"`` or ``cases = ["a", "b"]``
    (problem objects and factories are Python: use :class:`SweepSpec` from a script).
    The other fields are those of :class:`SweepSpec` (``methods``,
    ``internal_model_orders``, ``extra_orders``, ``relative_degrees``, ``options``,
    ``time_limit``).

    Raises
    ------
    InvalidSpecError
        Naming the first malformed field and the expected form.
    """
    from .cases import CASE_NAMES

    known = ({f.name for f in dataclasses.fields(SweepSpec)} - {"problems", "parameters"}) \
        | set(_TOML_FIELDS)
    unknown = sorted(set(data) - known)
    if unknown:
        hints = "".join(did_you_mean(name, known) for name in unknown)
        raise InvalidSpecError(f"unknown field(s) {unknown}{hints}; expected some of {sorted(known)}")
    if "cases" in data:
        cases = require(data, "cases", list, "", f"a list of names from {CASE_NAMES}")
        if not cases or not all(isinstance(c, str) for c in cases):
            raise InvalidSpecError(f"field 'cases' = {cases!r}: expected a non-empty list of case names")
    else:
        cases = [require(data, "case", str, "", f"one of {CASE_NAMES} (or cases = [...])")]
    for case in cases:
        if case not in CASE_NAMES:
            field_name = "cases" if "cases" in data else "case"
            raise InvalidSpecError(f"field '{field_name}' = {case!r}{did_you_mean(case, CASE_NAMES)}: "
                                   f"expected one of {CASE_NAMES}")
    methods = require(data, "methods", list, "", "a list of method names")
    if not methods or not all(isinstance(m, str) for m in methods):
        raise InvalidSpecError(f"field 'methods' = {methods!r}: expected a non-empty list of method names")
    options = data.get("options", {})
    if not isinstance(options, dict):
        raise InvalidSpecError(f"field 'options' = {options!r}: expected a table of option = [values]")
    for name, values in options.items():
        if not isinstance(values, list) or not values:
            raise InvalidSpecError(f"field 'options.{name}' = {values!r}: expected a non-empty list of values")
    time_limit = data.get("time_limit", 60.0)
    if isinstance(time_limit, bool) or not isinstance(time_limit, (int, float)) or time_limit <= 0:
        raise InvalidSpecError(f"field 'time_limit' = {time_limit!r}: expected a positive number of seconds")
    return SweepSpec(
        problems=cases[0] if len(cases) == 1 else tuple(cases), methods=tuple(methods),
        internal_model_orders=_int_list(data, "internal_model_orders", (0,)),
        extra_orders=_int_list(data, "extra_orders", (0,)),
        relative_degrees=_int_list(data, "relative_degrees", None),
        options={name: tuple(values) for name, values in options.items()},
        time_limit=float(time_limit),
    )


def load_sweep_spec(path: str) -> tuple[SweepSpec, Mapping[str, Any]]:
    """Read a TOML sweep spec; returns the spec and its ``output`` table."""
    data = read_toml(path)
    output = data.get("output", {})
    if not isinstance(output, dict):
        raise InvalidSpecError(f"field 'output' = {output!r}: expected a table with csv/json/markdown paths")
    return sweep_spec_from_mapping(data), output
