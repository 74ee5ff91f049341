"""Method comparison on the built-in cases: one table and one figure per case.

Every method runs on the same problem, and every filter is judged by the same
independent yardsticks, whatever produced it:

* gamma (29): the verified gamma of the inner-loop problem (29) with the case's
  weights (:func:`qconvex.evaluate`), and ||W_TD Q||_inf;
* gamma (20): the verified gamma of the closed-loop problem (20) with the case's
  Pn, C, W_T and W_SD, and ||W_T T||_inf of (16)
  (:func:`qconvex.closed_loop.evaluate_closed_loop`);
* the low-frequency disturbance attenuation 20 log10 |S(j w_d)| of (18) and the
  DOB's share 20 log10 |1 - Q(j w_d)|, at w_d = w_c / 10
  (:func:`qconvex.closed_loop.low_frequency_attenuation`);
* the -3 dB bandwidth of Q, the peak of |1 - Q|, the design time and number of
  solves; optionally the stability over the case's perturbation set
  (:func:`qconvex.closed_loop.check_plant_family`, Nyquist with the exact delay);
* /limit (29) and /limit (20): each gamma as a fraction of the certified upper bound
  of :func:`qconvex.hinf_limit` on the same problem, (29) or the closed loop (20)
  itself, for the relative degree k (1 is the best any stable filter can do).  The
  two limits are rows of their own (their full-order filters, measured alike).

The variants (:data:`DEFAULT_VARIANTS`): the classical filters at n = k + q, the
H-infinity synthesis at full order and reduced to n, the SOCP with fixed family
poles (bandwidth search only), with pole updates, with the poles of the H-infinity
design, and its default, the LMI, the direct SOCP of (20), and the two limits.  The
fixed-order methods use n = k + q + ``order_offset`` (2 by default).

Designs run in worker processes on the local cores; progress is printed as they
finish; a failed design is a row with its error, never a lost run.
"""

from __future__ import annotations

import concurrent.futures
import csv
import io
import json
import math
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .cases import CASE_NAMES, load_case
from .closed_loop import (
    ClosedLoopProblem,
    DobLoop,
    check_plant_family,
    low_frequency_attenuation,
    simulate_step_disturbance,
)
from .errors import (InvalidOptionError, InvalidSpecError, QconvexError, UnknownNameError,
                     did_you_mean)
from .evaluation import evaluate
from .progress import ProgressBar
from .qfilter import as_filter_coefficients
from .structure import Structure
from .workers import stop_pool, submit, worker_count, worker_pool

__all__ = ["Variant", "DEFAULT_VARIANTS", "ComparisonRow", "Comparison", "compare",
           "comparison_jobs", "run_comparison_job"]

#: Order above k + q of the fixed-order methods.
DEFAULT_ORDER_OFFSET = 2
#: Internal-model orders compared by default.
DEFAULT_INTERNAL_MODEL_ORDERS: tuple[int, ...] = (0, 1)
#: Time limit (s) of each design in a comparison.
DEFAULT_TIME_LIMIT = 60.0
#: Length of the step-disturbance simulation, in periods of the outer crossover.
STEP_PERIODS = 3.0


@dataclass(frozen=True)
class Variant:
    """One method with its options, as a column of the comparison.

    Attributes
    ----------
    label : str
        Name in tables and legends.
    method : str
        ``design(..., method=...)``.
    options : tuple of (str, value)
        Route options.
    classical : bool
        Uses n = k + q (no free numerator coefficients) instead of k + q + offset.
    closed_loop : bool
        Designed on the closed-loop problem (20) instead of (29).
    limit : bool
        The full-order limit :func:`qconvex.hinf_limit` of that problem for the
        case's k and the row's q (``method`` is "hinf"); its certified upper bound
        is the denominator of the table's fractions.
    """

    label: str
    method: str
    options: tuple[tuple[str, Any], ...] = ()
    classical: bool = False
    closed_loop: bool = False
    limit: bool = False


DEFAULT_VARIANTS: tuple[Variant, ...] = (
    Variant("binomial", "binomial", classical=True),
    Variant("butterworth", "butterworth", classical=True),
    Variant("hinf (full order)", "hinf"),
    Variant("hinf reduced", "hinf", (("reduce_order", True),)),
    Variant("socp family poles", "socp", (("hinf_start", False), ("pole_updates", 0))),
    Variant("socp pole updates", "socp", (("hinf_start", False),)),
    Variant("socp hinf poles", "socp", (("poles", "hinf"),)),
    Variant("socp default", "socp"),
    Variant("lmi", "lmi"),
    Variant("socp (20) direct", "socp", closed_loop=True),
    Variant("limit (29)", "hinf", limit=True),
    Variant("limit (20)", "hinf", closed_loop=True, limit=True),
)


@dataclass(frozen=True)
class ComparisonJob:
    """One design of a comparison (picklable for worker processes)."""

    index: int
    case: str
    internal_model_order: int
    variant: Variant
    order_offset: int
    time_limit: float
    plant_family: bool


@dataclass(frozen=True)
class ComparisonRow:
    """One design's verified figures (NaN-free: missing figures are None).

    Attributes
    ----------
    case, label, method : str
        Case, variant label and method.
    internal_model_order : int
        q.
    structure : str
        The Omega(n, k, q) of the returned filter (the full-order hinf filter has
        its own n).
    requested_structure : str
        The Omega(n, k, q) asked for.
    order : int or None
        The order of the returned filter (differs from the n asked for the
        full-order hinf).
    gamma_29, robustness_norm : float or None
        Verified gamma of (29) on the case's weights and ||W_TD Q||_inf.
    gamma_20, robust_stability_norm : float or None
        Verified gamma of (20) and ||W_T T||_inf of (16).
    upper_bound : float or None
        For a limit row: the certified upper bound of its problem.
    limit_of : str
        "29" or "20" for a limit row (the problem it bounds), else "".
    fraction_29, fraction_20 : float or None
        gamma_29 and gamma_20 over the upper bounds of the limit rows of the same
        case and q (None without that limit row or without a certified bound).
    sensitivity_db, observer_db : float or None
        20 log10 |S(j w_d)| and 20 log10 |1 - Q(j w_d)|, w_d = w_c / 10.
    bandwidth : float or None
        -3 dB bandwidth of Q (rad/s).
    sensitivity_peak : float or None
        ||1 - Q||_inf.
    stable_plants : str
        "stable/total" over the perturbation set, or "" when not checked.
    wall_time : float
        Design time (s).
    n_solves : int
        Inner solves.
    status : str
        Search status, or "error".
    error : str
        The exception, for a failed design.
    numerator, denominator : tuple of float
        Q's coefficients (descending), for figures and JSON.
    """

    case: str
    internal_model_order: int
    label: str
    method: str
    structure: str
    requested_structure: str = ""
    order: int | None = None
    gamma_29: float | None = None
    robustness_norm: float | None = None
    gamma_20: float | None = None
    robust_stability_norm: float | None = None
    upper_bound: float | None = None
    limit_of: str = ""
    fraction_29: float | None = None
    fraction_20: float | None = None
    sensitivity_db: float | None = None
    observer_db: float | None = None
    bandwidth: float | None = None
    sensitivity_peak: float | None = None
    stable_plants: str = ""
    wall_time: float = 0.0
    n_solves: int = 0
    status: str = "error"
    error: str = ""
    numerator: tuple[float, ...] = field(default=(), repr=False)
    denominator: tuple[float, ...] = field(default=(), repr=False)

    @property
    def succeeded(self) -> bool:
        """A filter was designed and verified."""
        return not self.error


def closed_loop_problem_of(case_name: str, internal_model_order: int) -> ClosedLoopProblem:
    """The closed-loop problem (20) of a case for q (Pn, C, W_T, W_SD of the case)."""
    case = load_case(case_name)
    return ClosedLoopProblem(case.nominal_plant, case.controller, case.uncertainty_weight,
                             case.sensitivity_weight(internal_model_order))


def comparison_jobs(
    cases: Sequence[str],
    internal_model_orders: Sequence[int] | None = None,
    variants: Sequence[Variant] = DEFAULT_VARIANTS,
    order_offset: int = DEFAULT_ORDER_OFFSET,
    time_limit: float = DEFAULT_TIME_LIMIT,
    plant_family: bool = False,
) -> list[ComparisonJob]:
    """The designs of a comparison, in table order.

    Every input is checked here, before any design runs (so that a bad value is one
    error in the caller's process, not one per worker).

    Raises
    ------
    UnknownNameError
        For an unknown case name (a ``ValueError``, with the nearest name).
    InvalidSpecError
        For an empty variant list or a negative order offset.
    InvalidOptionError, UnknownOptionError
        For a time limit or a variant option its method rejects.
    """
    from .limits import check_time_limit
    from .pipeline import make_route

    unknown = sorted(set(cases) - set(CASE_NAMES))
    if unknown:
        hint = did_you_mean(unknown[0], CASE_NAMES)
        raise UnknownNameError(f"unknown case(s) {unknown}{hint}; choose from {CASE_NAMES}")
    if not variants:
        raise InvalidSpecError("at least one variant is needed")
    if isinstance(order_offset, bool) or not isinstance(order_offset, int) or order_offset < 0:
        raise InvalidOptionError(f"order_offset = {order_offset!r}: n - k - q of the fixed-order "
                                 "methods must be an integer >= 0 (default 2)")
    check_time_limit(time_limit)
    for variant in variants:
        make_route(variant.method, {**dict(variant.options), "time_limit": time_limit})
    orders = tuple(internal_model_orders or DEFAULT_INTERNAL_MODEL_ORDERS)
    jobs = []
    for case in cases:
        for q in orders:
            for variant in variants:
                jobs.append(ComparisonJob(len(jobs), case, q, variant, order_offset, time_limit, plant_family))
    return jobs


def run_comparison_job(job: ComparisonJob) -> ComparisonRow:
    """Design one filter and measure it; errors become a row (never raised)."""
    from .pipeline import design

    case = load_case(job.case)
    q, k = job.internal_model_order, case.relative_degree
    n = k + q + (0 if job.variant.classical else job.order_offset)
    structure = Structure(n, k, q)
    base = dict(case=job.case, internal_model_order=q, label=job.variant.label,
                method=job.variant.method, structure=str(structure),
                requested_structure=str(structure),
                limit_of=("20" if job.variant.closed_loop else "29") if job.variant.limit else "")
    inner = case.inner_loop_problem(q)
    closed = closed_loop_problem_of(job.case, q)
    options = dict(job.variant.options)
    start = time.perf_counter()
    upper = None
    try:
        problem = closed if job.variant.closed_loop else inner
        if job.variant.limit:
            from .physical_limit import hinf_limit

            limit = hinf_limit(problem, k, q, time_limit=job.time_limit, **options)
            result, upper = limit.design, (limit.upper if limit.upper_certified else None)
        else:
            result = design(problem, structure, method=job.variant.method, time_limit=job.time_limit,
                            **options)
    except QconvexError as error:
        return ComparisonRow(**base, wall_time=time.perf_counter() - start,
                             status=getattr(getattr(error, "status", None), "value", "error"),
                             error=f"{type(error).__name__}: {error}")
    q_filter = result.q_filter
    inner_evaluation = evaluate(inner, q_filter)
    closed_evaluation = evaluate(closed, q_filter)
    attenuation = low_frequency_attenuation(closed, q_filter)
    coefficients = as_filter_coefficients(q_filter)
    stable = ""
    if job.plant_family:
        report = check_plant_family(closed, q_filter, case.perturbed_plants, delay=case.delay)
        stable = f"{report.stable_count}/{len(report.checks)}"
    base["structure"] = str(result.structure)
    return ComparisonRow(
        **base, order=coefficients.order,
        gamma_29=inner_evaluation.gamma, robustness_norm=inner_evaluation.robustness_norm,
        gamma_20=closed_evaluation.gamma, robust_stability_norm=closed_evaluation.robust_stability_norm,
        upper_bound=upper, sensitivity_db=attenuation.sensitivity_db, observer_db=attenuation.observer_db,
        bandwidth=coefficients.bandwidth(), sensitivity_peak=inner_evaluation.sensitivity_peak,
        stable_plants=stable, wall_time=result.statistics.wall_time,
        n_solves=result.statistics.n_solves, status=result.statistics.status.value,
        numerator=tuple(float(v) for v in q_filter.num[0][0]),
        denominator=tuple(float(v) for v in q_filter.den[0][0]),
    )


def _order_cell(row: ComparisonRow) -> str | None:
    if row.order is None:
        return None
    asked = row.requested_structure or row.structure
    if asked and asked != row.structure:
        return f"{row.order} (asked {_order_of(asked)})"
    return str(row.order)


def _order_of(structure: str) -> str:
    """n of a printed structure "Omega(n=5, k=2, q=1)"."""
    return structure.split("n=", 1)[1].split(",", 1)[0] if "n=" in structure else "?"


def _gamma_29_na(row: ComparisonRow) -> str | None:
    if row.gamma_29 == 0.0 and row.robustness_norm is not None and row.robustness_norm >= 1.0:
        return ("gamma (29) n/a: ||W_TD Q||_inf >= 1, the filter lies outside the feasible set of "
                "(29), which gives it no gamma (a design of (20) is bound by W_T of (16), not by "
                "the inner-loop W_TD; its ||W_TD Q|| is shown as measured)")
    return None


def _gamma_20_na(row: ComparisonRow) -> str | None:
    if row.gamma_20 == 0.0 and row.robust_stability_norm is not None \
            and row.robust_stability_norm >= 1.0:
        return ("gamma (20) n/a: ||W_T T||_inf >= 1, the robust-stability condition (16) fails "
                "for W_T, so (20) gives the filter no gamma")
    return None


#: The table's columns: (header, value of a row, format, why it does not apply or
#: None).  The one place to add a column (or a kind of row: a getter returning None
#: shows "-", a reason shows "n/a" with a footnote).
_COLUMNS: tuple[tuple[str, Callable[[ComparisonRow], Any], str, Callable[[ComparisonRow], str | None]], ...] = (
    ("method", lambda r: r.label, "{}", lambda r: None),
    ("structure", lambda r: r.structure.replace("Omega", ""), "{}", lambda r: None),
    ("order", _order_cell, "{}", lambda r: None),
    ("gamma (29)", lambda r: r.gamma_29, "{:.5g}", _gamma_29_na),
    ("gamma (20)", lambda r: r.gamma_20, "{:.5g}", _gamma_20_na),
    ("/limit (29)", lambda r: r.fraction_29, "{:.4f}", lambda r: None),
    ("/limit (20)", lambda r: r.fraction_20, "{:.4f}", lambda r: None),
    ("‖W_TD Q‖", lambda r: r.robustness_norm, "{:.4f}", lambda r: None),
    ("‖W_T T‖", lambda r: r.robust_stability_norm, "{:.4f}", lambda r: None),
    ("|S(jw_d)| dB", lambda r: r.sensitivity_db, "{:.1f}", lambda r: None),
    ("|1-Q(jw_d)| dB", lambda r: r.observer_db, "{:.1f}", lambda r: None),
    ("-3 dB bw [rad/s]", lambda r: r.bandwidth, "{:.4g}", lambda r: None),
    ("‖1-Q‖", lambda r: r.sensitivity_peak, "{:.3f}", lambda r: None),
    ("stable", lambda r: r.stable_plants, "{}", lambda r: None),
    ("time [s]", lambda r: r.wall_time, "{:.2f}", lambda r: None),
    ("solves", lambda r: r.n_solves, "{}", lambda r: None),
    ("status", lambda r: r.status, "{}", lambda r: None),
)

#: Footnote markers of a table.
_MARKERS = "¹²³⁴⁵⁶⁷⁸⁹"


def _cell(value: Any, form: str) -> str:
    if value is None or value == "":
        return "-"
    if isinstance(value, str):
        return value
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else "-inf"
    return form.format(value)


def _figure(row: ComparisonRow, column: tuple) -> str:
    """A row's cell of a column, "n/a" where the column does not apply."""
    _, get, form, not_applicable = column
    return "n/a" if not_applicable(row) else _cell(get(row), form)


def _table(rows: Sequence[ComparisonRow], columns: Sequence[tuple]) -> list[str]:
    """Markdown lines of one table with its footnotes (n/a cells)."""
    notes: list[str] = []
    lines = ["| " + " | ".join(column[0] for column in columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = []
        for _, get, form, not_applicable in columns:
            reason = not_applicable(row)
            if reason is None:
                cells.append(_cell(get(row), form))
                continue
            if reason not in notes:
                notes.append(reason)
            cells.append(f"n/a{_MARKERS[notes.index(reason) % len(_MARKERS)]}")
        lines.append("| " + " | ".join(cells) + " |")
    if notes:
        lines.append("")
        lines += [f"{_MARKERS[i % len(_MARKERS)]} {note}" for i, note in enumerate(notes)]
    return lines


@dataclass(frozen=True)
class Comparison:
    """The rows of a comparison, in (case, q, variant) order, with reports.

    Attributes
    ----------
    rows : tuple of ComparisonRow
    """

    rows: tuple[ComparisonRow, ...]
    #: The figures :func:`compare` drew while it ran (``figures=``), one per (case, q).
    figure_paths: tuple[Path, ...] = ()

    def groups(self) -> list[tuple[str, int, list[ComparisonRow]]]:
        """Rows grouped by (case, q), in order."""
        groups: dict[tuple[str, int], list[ComparisonRow]] = {}
        for row in self.rows:
            groups.setdefault((row.case, row.internal_model_order), []).append(row)
        return [(case, q, rows) for (case, q), rows in groups.items()]

    def to_markdown(self) -> str:
        """One Markdown table per (case, q), with footnotes for the figures that do not
        apply to a row ("n/a"); failed designs listed with their errors."""
        columns = [c for c in _COLUMNS if c[0] != "stable" or any(r.stable_plants for r in self.rows)]
        parts = []
        for case, q, rows in self.groups():
            parts.append(f"### {case}, q = {q}\n")
            parts += _table([row for row in rows if row.succeeded], columns)
            for row in rows:
                if not row.succeeded:
                    parts.append(f"\n- {row.label} {row.structure}: {row.error}")
            parts.append("")
        return "\n".join(parts)

    def records(self) -> list[dict[str, Any]]:
        """Flat dicts (one per row) without the coefficients."""
        names = [f for f in ComparisonRow.__dataclass_fields__ if f not in ("numerator", "denominator")]
        return [{name: getattr(row, name) for name in names} for row in self.rows]

    def to_csv(self, path: str | Path | None = None) -> str:
        """CSV text of :meth:`records` (written to ``path`` when given)."""
        records = self.records()
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(records[0]) if records else [])
        writer.writeheader()
        writer.writerows(records)
        return _write(buffer.getvalue(), path)

    def to_json(self, path: str | Path | None = None) -> str:
        """JSON text of every row, coefficients included."""
        from .jsonable import to_jsonable

        return _write(json.dumps(to_jsonable(list(self.rows)), indent=2, allow_nan=False), path)

    def figures(self, directory: str | Path, units: str = "rad/s") -> list[Path]:
        """Write one PNG per (case, q) and return the paths (see :func:`plot_comparison`)."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        return [_draw_group((case, q, tuple(rows), str(directory), units))
                for case, q, rows in self.groups()]

    def write(self, directory: str | Path, figures: bool = True) -> list[Path]:
        """Write comparison.md, comparison.csv, comparison.json and (``figures``) the
        figures into ``directory``/figures; returns the paths written."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        written = [directory / "comparison.md", directory / "comparison.csv", directory / "comparison.json"]
        _write(self.to_markdown(), written[0])
        self.to_csv(written[1])
        self.to_json(written[2])
        return written + (self.figures(directory / "figures") if figures else [])


def _draw_group(item: tuple[str, int, tuple[ComparisonRow, ...], str, str]) -> Path:
    """Draw and save the figure of one (case, q): item = (case, q, its rows, directory,
    units); returns the path.  The limits' full-order filters are yardsticks, not
    designs to compare, and are left out."""
    case, q, rows, directory, units = item
    figure = plot_comparison(case, q, [row for row in rows if row.succeeded and not row.limit_of],
                             units=units)
    path = Path(directory) / f"{case}_q{q}.png"
    figure.savefig(path, dpi=110)
    return path


def _write(text: str, path: str | Path | None) -> str:
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


def compare(
    cases: Sequence[str] = CASE_NAMES,
    internal_model_orders: Sequence[int] | None = None,
    variants: Sequence[Variant] = DEFAULT_VARIANTS,
    *,
    order_offset: int = DEFAULT_ORDER_OFFSET,
    time_limit: float = DEFAULT_TIME_LIMIT,
    plant_family: bool = False,
    max_workers: int | None = None,
    progress: Callable[[str], None] | None = None,
    progress_bar: bool | None = None,
    figures: str | Path | None = None,
) -> Comparison:
    """Run every variant on every case and q, in parallel, and collect the rows.

    Parameters
    ----------
    cases : sequence of str
        Built-in case names.
    internal_model_orders : sequence of int, optional
        Values of q (default :data:`DEFAULT_INTERNAL_MODEL_ORDERS`).
    variants : sequence of Variant
        The methods (default :data:`DEFAULT_VARIANTS`).
    order_offset : int
        n - k - q of the fixed-order methods.
    time_limit : float
        Seconds per design.
    plant_family : bool
        Also check stability over each case's perturbation set (slower).
    max_workers : int, optional
        Worker processes (default: all cores; 1 runs in this process).
    progress : callable, optional
        Called with one line of text per finished design.
    progress_bar : bool, optional
        Draw a progress bar on stderr (default: only when stderr is a terminal).
    figures : str or Path, optional
        A directory for one figure per (case, q) (:func:`plot_comparison`), each drawn
        as soon as the designs of its group are done: in a worker, ahead of the
        designs not started yet, so that drawing overlaps the designs instead of
        following them (measured: 0.9 s a figure, 9 s for ``--case all``).  The paths
        are in :attr:`Comparison.figure_paths`.

    Returns
    -------
    Comparison

    Raises
    ------
    UnknownNameError, InvalidSpecError, InvalidOptionError, UnknownOptionError
        For a bad input (:func:`comparison_jobs`; ``max_workers`` below 1), before any
        design runs.
    """
    workers = worker_count(max_workers)
    jobs = comparison_jobs(cases, internal_model_orders, variants, order_offset, time_limit, plant_family)
    rows: dict[int, ComparisonRow] = {}

    bar = ProgressBar(len(jobs), "compare", enabled=progress_bar)

    def report(job: ComparisonJob, row: ComparisonRow) -> None:
        rows[job.index] = row
        bar.update(f"{job.case} q={job.internal_model_order} {job.variant.label}")
        if progress is not None:
            figure = (f"gamma(29) {_figure(row, _COLUMNS[3])}, gamma(20) {_figure(row, _COLUMNS[4])}"
                      if row.succeeded else row.error.split(":")[0])
            line = (f"[{len(rows)}/{len(jobs)}] {job.case} q={job.internal_model_order} "
                    f"{job.variant.label}: {figure} ({row.wall_time:.1f} s)")
            # print goes through the bar, so that lines and bar do not interleave
            (bar.write if progress is print else progress)(line)

    # the figure of a (case, q) is drawn once all its rows are in
    group_sizes: dict[tuple[str, int], int] = {}
    for job in jobs:
        key = (job.case, job.internal_model_order)
        group_sizes[key] = group_sizes.get(key, 0) + 1
    group_rows: dict[tuple[str, int], list[tuple[int, ComparisonRow]]] = {}
    drawn: dict[tuple[str, int], Path] = {}
    directory = None if figures is None else Path(figures)
    if directory is not None:
        directory.mkdir(parents=True, exist_ok=True)

    def finished_group(job: ComparisonJob, row: ComparisonRow) -> tuple | None:
        """The figure job of the row's group when this row completes it, else None."""
        key = (job.case, job.internal_model_order)
        group_rows.setdefault(key, []).append((job.index, row))
        if directory is None or len(group_rows[key]) < group_sizes[key]:
            return None
        ordered = tuple(item for _, item in sorted(group_rows[key], key=lambda pair: pair[0]))
        return (key[0], key[1], ordered, str(directory), "rad/s")

    with bar:
        if workers == 1:
            for job in jobs:
                row = run_comparison_job(job)
                report(job, row)
                figure_job = finished_group(job, row)
                if figure_job is not None:
                    try:
                        drawn[figure_job[:2]] = _draw_group(figure_job)
                    except Exception as error:  # a figure is not worth the rows
                        _figure_failed(figure_job[:2], error)
        else:
            pool = worker_pool(workers)
            try:
                # at most two designs per worker are submitted at a time, so that a
                # group's figure, submitted when its last row is in, runs next
                waiting = iter(jobs)
                designs: dict[concurrent.futures.Future, ComparisonJob] = {}
                drawings: dict[concurrent.futures.Future, tuple[str, int]] = {}

                def top_up() -> None:
                    while len(designs) < 2 * workers:
                        job = next(waiting, None)
                        if job is None:
                            return
                        designs[submit(pool, run_comparison_job, job)] = job

                top_up()
                while designs or drawings:
                    done, _ = concurrent.futures.wait(
                        [*designs, *drawings], return_when=concurrent.futures.FIRST_COMPLETED)
                    for future in done:
                        if future in drawings:
                            key = drawings.pop(future)
                            try:
                                drawn[key] = future.result()
                            except Exception as error:  # a figure is not worth the rows
                                _figure_failed(key, error)
                            continue
                        job = designs.pop(future)
                        row = future.result()
                        report(job, row)
                        figure_job = finished_group(job, row)
                        if figure_job is not None:
                            drawings[submit(pool, _draw_group, figure_job)] = figure_job[:2]
                    top_up()
            except BaseException:
                stop_pool(pool)
                raise
            pool.shutdown(wait=True)
    return Comparison(with_fractions([rows[index] for index in sorted(rows)]),
                      figure_paths=tuple(drawn[key] for key in group_sizes if key in drawn))


def _figure_failed(key: tuple[str, int], error: Exception) -> None:
    """Warn that the figure of a (case, q) could not be drawn; the rows stand."""
    warnings.warn(f"the figure of {key[0]}, q = {key[1]} could not be drawn "
                  f"({type(error).__name__}: {error}); the rows are complete without it",
                  RuntimeWarning, stacklevel=3)


def with_fractions(rows: Sequence[ComparisonRow]) -> tuple[ComparisonRow, ...]:
    """The rows with gamma (29) and gamma (20) as fractions of their case's limits.

    The limit rows of a (case, q) give the certified upper bounds (variants with
    ``limit=True``: on (29), and on the closed loop (20)); rows of a group without a
    limit row keep None.
    """
    bounds: dict[tuple[str, int, str], float] = {}
    for row in rows:
        if row.limit_of and row.upper_bound is not None and row.upper_bound > 0:
            bounds[(row.case, row.internal_model_order, row.limit_of)] = row.upper_bound

    def fraction(gamma: float | None, key: tuple[str, int, str]) -> float | None:
        bound = bounds.get(key)
        return None if gamma is None or bound is None else gamma / bound

    return tuple(replace(row, fraction_29=fraction(row.gamma_29, (row.case, row.internal_model_order, "29")),
                         fraction_20=fraction(row.gamma_20, (row.case, row.internal_model_order, "20")))
                 for row in rows)


def _colors(count: int) -> list:
    """Distinct colours for up to 20 designs (no greys: those are the baselines)."""
    from matplotlib import colormaps

    palette = colormaps["tab20"].colors
    order = [0, 2, 4, 6, 8, 10, 12, 16, 18, 1, 3, 5, 7, 9, 11, 13, 17, 19]
    return [palette[order[index % len(order)]] for index in range(count)]


def plot_comparison(case_name: str, internal_model_order: int, rows: Sequence[ComparisonRow],
                    units: str = "rad/s"):
    """Four panels for one case and q, every design overlaid, the legend at the side.

    |Q| against 1/|W_TD|; |1 - Q| against 1/(gamma* |W_C|) (gamma* the best verified
    gamma of (29) among the designs); closed-loop |S| of (18) against 1/|W_SD| and |T|
    of (13) against 1/|W_T|; the output after a unit step input disturbance on the
    nominal loop, with the loop without DOB.  Bounds are black dashed and drawn on
    top of the designs (coinciding curves cannot hide them).  The frequency range is
    fitted to the weights' corners and the filters' bandwidths
    (:func:`qconvex.plotting.fitted_band`), the time window to the transients of the
    designs (:func:`qconvex.plotting.transient_window`; ms when it is shorter than
    0.1 s).  One legend for all panels, right of them: each design as
    "label, Omega(n, k, q) of the returned filter".

    Returns
    -------
    matplotlib.figure.Figure
    """
    import control
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from .plotting import BOUND_ZORDER, fitted_band, transient_window

    case = load_case(case_name)
    q = internal_model_order
    inner = case.inner_loop_problem(q)
    closed = closed_loop_problem_of(case_name, q)
    filters = [control.tf(list(row.numerator), list(row.denominator)) for row in rows]
    coefficients_list = [as_filter_coefficients(f) for f in filters]
    low, high = fitted_band(inner, [type("_", (), {"coefficients": c})() for c in coefficients_list])
    low = min(low, closed.crossover_frequency() / 10 ** 0.5)
    omega = np.logspace(np.log10(low), np.log10(high), 1200)
    axis = omega / (2 * np.pi) if units == "Hz" else omega
    loop = closed.loop_gain(omega)
    figure = Figure(figsize=(14.0, 11.0), layout="constrained")
    panels = figure.subplot_mosaic([["q", "s"], ["cl", "t"], ["d", "d"]])
    ax_q, ax_s, ax_cl, ax_t, ax_d = (panels[key] for key in ("q", "s", "cl", "t", "d"))
    db = lambda values: 20 * np.log10(np.maximum(np.abs(values), 1e-300))
    best = max((row.gamma_29 for row in rows if row.gamma_29), default=None)
    bound = dict(color="k", ls="--", lw=1.6, zorder=BOUND_ZORDER)
    ax_q.semilogx(axis, -db(inner.robustness.response(omega)), **bound)
    if best:
        ax_s.semilogx(axis, -db(best * inner.performance.response(omega)), **bound)
    ax_cl.semilogx(axis, -db(case.sensitivity_weight(q)(1j * omega)), **bound)
    ax_t.semilogx(axis, -db(case.uncertainty_weight(1j * omega)), **bound)
    ax_cl.semilogx(axis, db(1.0 / (1.0 + loop)), "k:", lw=1.2)
    ax_t.semilogx(axis, db(loop / (1.0 + loop)), "k:", lw=1.2)
    duration = STEP_PERIODS * 2 * np.pi / closed.crossover_frequency()
    baseline = simulate_step_disturbance(DobLoop(case.nominal_plant, case.controller, None), duration)
    colors = _colors(len(rows))
    handles = []
    responses = []
    for index, (row, q_filter, coefficients) in enumerate(zip(rows, filters, coefficients_list)):
        color = colors[index]
        label = f"{row.label}, {row.structure.replace('Omega', 'Ω')}"
        q_values = coefficients.response(omega)
        one_minus = coefficients.sensitivity_response(omega)
        ax_q.semilogx(axis, db(q_values), color=color, lw=1.1)
        ax_s.semilogx(axis, db(one_minus), color=color, lw=1.1)
        ax_cl.semilogx(axis, db(one_minus / (1.0 + loop)), color=color, lw=1.1)
        ax_t.semilogx(axis, db((loop + q_values) / (1.0 + loop)), color=color, lw=1.1)
        handles.append(Line2D([], [], color=color, lw=1.4, label=label))
        try:
            response = simulate_step_disturbance(
                DobLoop(case.nominal_plant, case.controller, q_filter), duration)
        except QconvexError:
            continue  # an ill-conditioned interconnection: the frequency panels still show it
        responses.append((color, response))
    window = transient_window(baseline.t, [r.y for _, r in responses]) if responses else duration
    scale, time_unit = (1e3, "ms") if window < 0.1 else (1.0, "s")
    shown = [float(np.min(baseline.y[baseline.t <= window])), 0.0]
    for color, response in responses:
        keep = response.t <= window
        ax_d.plot(response.t[keep] * scale, response.y[keep], color=color, lw=1.1)
        shown += [float(np.min(response.y[keep])), float(np.max(response.y[keep]))]
    keep = baseline.t <= window
    ax_d.plot(baseline.t[keep] * scale, baseline.y[keep], "k:", lw=1.2)
    if len(shown) == 2:  # no DOB response: the baseline sets the scale
        shown.append(float(np.max(baseline.y[keep])))
    low_y, high_y = min(shown[1:]), max(shown[1:])
    pad = 0.15 * (high_y - low_y or 1.0)
    ax_d.set_ylim(low_y - pad, high_y + pad)
    ax_d.set_xlim(0.0, window * scale)
    ax_d.set_xlabel(f"time t [{time_unit}]")
    ax_d.set_ylabel("y / d₀  [plant output per unit\ninput disturbance, nominal Pn]")
    ax_d.grid(True, alpha=0.3)
    ax_q.set_ylabel("|Q(jω)| [dB]")
    ax_s.set_ylabel("|1 − Q(jω)| [dB]")
    ax_cl.set_ylabel("|S(jω)| = |1−Q| / |1+L| [dB]  (18)")
    ax_t.set_ylabel("|T(jω)| = |L+Q| / |1+L| [dB]  (13)")
    for ax in (ax_q, ax_s, ax_cl, ax_t):
        ax.set_xlabel(f"frequency ω [{units}]" if units == "rad/s" else f"frequency f [{units}]")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlim(axis[0], axis[-1])
    ax_q.set_ylim(-80, 20)
    ax_s.set_ylim(-120, 20)
    ax_cl.set_ylim(-160, 20)
    ax_t.set_ylim(-80, 20)
    styles = [
        Line2D([], [], **{**bound, "zorder": 1}, label="black dashed: the bound of each panel\n"
               "1/|W_TD|, 1/(γ*|W_C|)" + (f" (γ* = {best:.4g})" if best else "") + ",\n1/|W_SD|, 1/|W_T|"),
        Line2D([], [], color="k", ls=":", lw=1.2, label=f"dotted: without DOB (|S0|, |T0|, y;\n"
               f"peak y {np.max(np.abs(baseline.y)):.3g} may leave the axes)"),
    ]
    figure.legend(handles=handles + styles, loc="outside right upper", fontsize=8, frameon=False,
                  title=f"{case_name}, q = {q}")
    figure.suptitle(f"{case.title}: q = {q}, methods compared (bounds dashed)")
    return figure
