"""Ablation sweeps: one design per combination of parameters, as a tidy table.

A :class:`SweepSpec` names a built-in case and the axes to sweep: methods,
internal-model orders q, orders n (as n - k - q), relative degrees k and any route
option (pole family, bandwidth, grid density, lambda, cone form, ...).  The
combinations are the Cartesian product of the axes, restricted per method to

* the options that method's route accepts (an option axis is ignored for methods
  that do not take it), and
* the structures it fits (classical filters only n = k + q),

and every combination gives exactly one :class:`SweepRow`, failures included (with
the error's type and message), so a study never loses a run silently.

Runs are independent and go to worker processes on the local cores by default, or
to a Dask cluster when a ``dask.distributed.Client`` is passed.  Rows come back in
combination order, and designs are deterministic, so the same sweep gives the same
table (the wall-time column aside).
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import io
import itertools
import json
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from .errors import InvalidSpecError, QconvexError
from .spec import read_toml, require
from .structure import Structure

__all__ = ["SweepSpec", "SweepJob", "SweepRow", "SweepTable", "sweep", "sweep_jobs",
           "run_job", "sweep_spec_from_mapping", "load_sweep_spec"]


@dataclass(frozen=True)
class SweepSpec:
    """The axes of a sweep.

    Parameters
    ----------
    case : str
        Built-in case name (:data:`qconvex.cases.CASE_NAMES`).
    methods : tuple of str
        Design methods.
    internal_model_orders : tuple of int
        Values of q; the case's problem (29) is built for each.
    extra_orders : tuple of int
        Values of n - k - q (classical methods take only 0).
    relative_degrees : tuple of int, optional
        Values of k; default the case's smallest admissible k.
    options : mapping of str to tuple
        Route option axes, e.g. ``{"scan_points": (21, 41)}``.
    time_limit : float
        Seconds per design (passed to every route).
    """

    case: str
    methods: tuple[str, ...]
    internal_model_orders: tuple[int, ...] = (0,)
    extra_orders: tuple[int, ...] = (0,)
    relative_degrees: tuple[int, ...] | None = None
    options: Mapping[str, tuple] = field(default_factory=dict)
    time_limit: float = 60.0


@dataclass(frozen=True)
class SweepJob:
    """One combination: everything needed to run one design in any process."""

    index: int
    case: str
    method: str
    order: int
    relative_degree: int
    internal_model_order: int
    options: tuple[tuple[str, Any], ...]
    time_limit: float


@dataclass(frozen=True)
class SweepRow:
    """One row of the tidy table: the job's parameters and the design's results.

    ``gamma`` is the verified gamma of (29) (0 for a failed run, whose ``error``
    holds the exception type and message).
    """

    index: int
    case: str
    method: str
    order: int
    relative_degree: int
    internal_model_order: int
    options: tuple[tuple[str, Any], ...]
    gamma: float
    claimed_gamma: float | None
    robustness_norm: float | None
    result_order: int | None
    status: str
    n_solves: int
    wall_time: float
    error: str = ""


def sweep_jobs(spec: SweepSpec) -> list[SweepJob]:
    """The combinations of a spec, in a deterministic order (see the module notes)."""
    from .cases import load_case
    from .pipeline import ROUTES, available_methods

    case = load_case(spec.case)
    unknown = sorted(set(spec.methods) - set(available_methods()))
    if unknown:
        raise InvalidSpecError(f"unknown method(s) {unknown}; expected some of {available_methods()}")
    degrees = spec.relative_degrees or (case.relative_degree,)
    option_names = sorted(spec.options)
    jobs: list[SweepJob] = []
    for method in spec.methods:
        route = ROUTES[method]
        # options under an old name (e.g. the SOCP's formulation=, now cone_form=) are
        # passed on too: make_route maps them, with a DeprecationWarning
        accepted = {f.name for f in dataclasses.fields(route) if f.init} | set(route.renamed_options)
        names = [name for name in option_names if name in accepted]
        extras = (0,) if route.requires_classical_structure else spec.extra_orders
        for k, q, extra in itertools.product(degrees, spec.internal_model_orders, extras):
            for values in itertools.product(*(tuple(spec.options[name]) for name in names)):
                jobs.append(SweepJob(
                    index=len(jobs), case=spec.case, method=method, order=k + q + extra,
                    relative_degree=k, internal_model_order=q,
                    options=tuple(zip(names, values)), time_limit=spec.time_limit,
                ))
    return jobs


def run_job(job: SweepJob) -> SweepRow:
    """Run one design and turn its outcome (or error) into a row; never raises for
    errors of qconvex or of the route's options."""
    from .cases import load_case
    from .pipeline import design

    base = dict(index=job.index, case=job.case, method=job.method, order=job.order,
                relative_degree=job.relative_degree, internal_model_order=job.internal_model_order,
                options=job.options)
    try:
        problem = load_case(job.case).inner_loop_problem(job.internal_model_order)
        structure = Structure(job.order, job.relative_degree, job.internal_model_order)
        result = design(problem, structure, method=job.method, time_limit=job.time_limit,
                        **dict(job.options))
    except (QconvexError, TypeError, ValueError) as error:
        status = getattr(error, "status", None)
        return SweepRow(**base, gamma=0.0, claimed_gamma=None, robustness_norm=None, result_order=None,
                        status=getattr(status, "value", "error"), n_solves=0, wall_time=0.0,
                        error=f"{type(error).__name__}: {error}")
    return SweepRow(
        **base, gamma=result.gamma, claimed_gamma=result.claimed_gamma,
        robustness_norm=result.robustness_norm, result_order=result.evaluation.order,
        status=result.status.value, n_solves=result.statistics.n_solves,
        wall_time=result.statistics.wall_time,
    )


@dataclass(frozen=True)
class SweepTable:
    """The rows of a sweep, in combination order, with tidy exports."""

    rows: tuple[SweepRow, ...]

    @property
    def option_names(self) -> tuple[str, ...]:
        """Every option swept in any row, sorted."""
        return tuple(sorted({name for row in self.rows for name, _ in row.options}))

    def records(self, include_time: bool = True) -> list[dict[str, Any]]:
        """One flat dict per row; each option is its own column (None where n/a)."""
        names = self.option_names
        records = []
        for row in self.rows:
            record = {f.name: getattr(row, f.name) for f in dataclasses.fields(row) if f.name != "options"}
            options = dict(row.options)
            record.update({f"option.{name}": options.get(name) for name in names})
            if not include_time:
                record.pop("wall_time")
            records.append(record)
        return records

    def to_csv(self, path: str | None = None) -> str:
        """CSV text (written to ``path`` when given)."""
        records = self.records()
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(records[0]) if records else [])
        writer.writeheader()
        writer.writerows(records)
        return _written(buffer.getvalue(), path)

    def to_json(self, path: str | None = None) -> str:
        """JSON text (a list of records; written to ``path`` when given)."""
        from .jsonable import to_jsonable

        return _written(json.dumps(to_jsonable(self.records()), indent=2, allow_nan=False), path)

    def to_markdown(self) -> str:
        """A Markdown table of the main columns."""
        header = ["#", "method", "n", "k", "q", *self.option_names, "gamma", "||W_TD Q||", "status", "time [s]"]
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        for row in self.rows:
            options = dict(row.options)
            cells = [str(row.index), row.method, str(row.order), str(row.relative_degree),
                     str(row.internal_model_order), *(str(options.get(n, "")) for n in self.option_names),
                     f"{row.gamma:.5g}", "-" if row.robustness_norm is None else f"{row.robustness_norm:.4f}",
                     row.status if not row.error else f"{row.status}: {row.error[:60]}", f"{row.wall_time:.3f}"]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def to_dataframe(self):
        """The records as a pandas DataFrame (requires pandas)."""
        import pandas

        return pandas.DataFrame.from_records(self.records())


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
) -> SweepTable:
    """Run every combination of a sweep and return the tidy table.

    Parameters
    ----------
    spec : SweepSpec
        The axes.
    client : dask.distributed.Client, optional
        Run on this Dask cluster instead of local processes.
    max_workers : int, optional
        Local worker processes (default: the number of cores).
    parallel : bool, optional
        False runs every job in this process (no pool).

    Returns
    -------
    SweepTable
        One row per combination, in combination order.

    Examples
    --------
    >>> table = sweep(SweepSpec("two_inertia_joint", ("binomial",), (0, 1)), parallel=False)
    >>> len(table.rows)
    2
    """
    jobs = sweep_jobs(spec)
    if client is not None:
        futures = client.map(run_job, jobs, pure=False)
        rows = client.gather(futures)
    elif not parallel or len(jobs) <= 1:
        rows = [run_job(job) for job in jobs]
    else:
        workers = max_workers or os.cpu_count() or 1
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
            rows = list(pool.map(run_job, jobs))
    return SweepTable(tuple(sorted(rows, key=lambda row: row.index)))


def _int_list(data: Mapping[str, Any], key: str, default: Sequence[int] | None) -> tuple[int, ...] | None:
    if key not in data:
        return None if default is None else tuple(default)
    values = data[key]
    if not isinstance(values, list) or not values or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in values):
        raise InvalidSpecError(f"field '{key}' = {values!r}: expected a non-empty list of integers")
    return tuple(values)


def sweep_spec_from_mapping(data: Mapping[str, Any]) -> SweepSpec:
    """Validate a parsed TOML mapping (fields of :class:`SweepSpec`) into a SweepSpec.

    Raises
    ------
    InvalidSpecError
        Naming the first malformed field and the expected form.
    """
    from .cases import CASE_NAMES

    known = {f.name for f in dataclasses.fields(SweepSpec)} | {"output"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise InvalidSpecError(f"unknown field(s) {unknown}; expected some of {sorted(known)}")
    case = require(data, "case", str, "", f"one of {CASE_NAMES}")
    if case not in CASE_NAMES:
        raise InvalidSpecError(f"field 'case' = {case!r}: expected one of {CASE_NAMES}")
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
        case=case, methods=tuple(methods),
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
