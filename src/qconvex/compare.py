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
  (:func:`qconvex.closed_loop.check_plant_family`, Nyquist with the exact delay).

The variants (:data:`DEFAULT_VARIANTS`): the classical filters at n = k + q, the
H-infinity synthesis at full order and reduced to n, the SOCP with fixed family
poles (bandwidth search only), with pole updates, with the poles of the H-infinity
design, and its default, the LMI, and the direct SOCP of (20).  The fixed-order
methods use n = k + q + ``order_offset`` (2 by default).

Designs run in worker processes on the local cores; progress is printed as they
finish; a failed design is a row with its error, never a lost run.
"""

from __future__ import annotations

import concurrent.futures
import csv
import io
import json
import math
import os
import time
from dataclasses import dataclass, field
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
from .errors import QconvexError
from .evaluation import evaluate
from .qfilter import as_filter_coefficients
from .structure import Structure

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
    """

    label: str
    method: str
    options: tuple[tuple[str, Any], ...] = ()
    classical: bool = False
    closed_loop: bool = False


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
        The requested Omega(n, k, q).
    order : int or None
        The order of the returned filter (differs from n for the full-order hinf).
    gamma_29, robustness_norm : float or None
        Verified gamma of (29) on the case's weights and ||W_TD Q||_inf.
    gamma_20, robust_stability_norm : float or None
        Verified gamma of (20) and ||W_T T||_inf of (16).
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
    order: int | None = None
    gamma_29: float | None = None
    robustness_norm: float | None = None
    gamma_20: float | None = None
    robust_stability_norm: float | None = None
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

    Raises
    ------
    ValueError
        For an unknown case name or an empty variant list.
    """
    unknown = sorted(set(cases) - set(CASE_NAMES))
    if unknown:
        raise ValueError(f"unknown case(s) {unknown}; choose from {CASE_NAMES}")
    if not variants:
        raise ValueError("at least one variant is needed")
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
                method=job.variant.method, structure=str(structure))
    inner = case.inner_loop_problem(q)
    closed = closed_loop_problem_of(job.case, q)
    options = dict(job.variant.options)
    start = time.perf_counter()
    try:
        problem = closed if job.variant.closed_loop else inner
        result = design(problem, structure, method=job.variant.method, time_limit=job.time_limit, **options)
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
    return ComparisonRow(
        **base, order=coefficients.order,
        gamma_29=inner_evaluation.gamma, robustness_norm=inner_evaluation.robustness_norm,
        gamma_20=closed_evaluation.gamma, robust_stability_norm=closed_evaluation.robust_stability_norm,
        sensitivity_db=attenuation.sensitivity_db, observer_db=attenuation.observer_db,
        bandwidth=coefficients.bandwidth(), sensitivity_peak=inner_evaluation.sensitivity_peak,
        stable_plants=stable, wall_time=result.statistics.wall_time,
        n_solves=result.statistics.n_solves, status=result.statistics.status.value,
        numerator=tuple(float(v) for v in q_filter.num[0][0]),
        denominator=tuple(float(v) for v in q_filter.den[0][0]),
    )


_COLUMNS = (
    ("method", lambda r: r.label, "{}"),
    ("structure", lambda r: r.structure.replace("Omega", ""), "{}"),
    ("order", lambda r: r.order, "{}"),
    ("gamma (29)", lambda r: r.gamma_29, "{:.5g}"),
    ("gamma (20)", lambda r: r.gamma_20, "{:.5g}"),
    ("‖W_TD Q‖", lambda r: r.robustness_norm, "{:.4f}"),
    ("‖W_T T‖", lambda r: r.robust_stability_norm, "{:.4f}"),
    ("|S(jw_d)| dB", lambda r: r.sensitivity_db, "{:.1f}"),
    ("|1-Q(jw_d)| dB", lambda r: r.observer_db, "{:.1f}"),
    ("-3 dB bw [rad/s]", lambda r: r.bandwidth, "{:.4g}"),
    ("‖1-Q‖", lambda r: r.sensitivity_peak, "{:.3f}"),
    ("stable", lambda r: r.stable_plants, "{}"),
    ("time [s]", lambda r: r.wall_time, "{:.2f}"),
    ("solves", lambda r: r.n_solves, "{}"),
    ("status", lambda r: r.status, "{}"),
)


def _cell(value: Any, form: str) -> str:
    if value is None or value == "":
        return "-"
    if isinstance(value, float) and not math.isfinite(value):
        return "inf" if value > 0 else "-inf"
    return form.format(value)


@dataclass(frozen=True)
class Comparison:
    """The rows of a comparison, in (case, q, variant) order, with reports.

    Attributes
    ----------
    rows : tuple of ComparisonRow
    """

    rows: tuple[ComparisonRow, ...]

    def groups(self) -> list[tuple[str, int, list[ComparisonRow]]]:
        """Rows grouped by (case, q), in order."""
        groups: dict[tuple[str, int], list[ComparisonRow]] = {}
        for row in self.rows:
            groups.setdefault((row.case, row.internal_model_order), []).append(row)
        return [(case, q, rows) for (case, q), rows in groups.items()]

    def to_markdown(self) -> str:
        """One Markdown table per (case, q); failed designs listed with their errors."""
        columns = [c for c in _COLUMNS if c[0] != "stable" or any(r.stable_plants for r in self.rows)]
        parts = []
        for case, q, rows in self.groups():
            parts.append(f"### {case}, q = {q}\n")
            parts.append("| " + " | ".join(name for name, _, _ in columns) + " |")
            parts.append("|" + "---|" * len(columns))
            for row in rows:
                if row.succeeded:
                    parts.append("| " + " | ".join(_cell(get(row), form) for _, get, form in columns) + " |")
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
        paths = []
        for case, q, rows in self.groups():
            figure = plot_comparison(case, q, [row for row in rows if row.succeeded], units=units)
            path = directory / f"{case}_q{q}.png"
            figure.savefig(path, dpi=110)
            paths.append(path)
        return paths

    def write(self, directory: str | Path) -> list[Path]:
        """Write comparison.md, comparison.csv, comparison.json and the figures."""
        directory = Path(directory)
        directory.mkdir(parents=True, exist_ok=True)
        written = [directory / "comparison.md", directory / "comparison.csv", directory / "comparison.json"]
        _write(self.to_markdown(), written[0])
        self.to_csv(written[1])
        self.to_json(written[2])
        return written + self.figures(directory / "figures")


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

    Returns
    -------
    Comparison
    """
    jobs = comparison_jobs(cases, internal_model_orders, variants, order_offset, time_limit, plant_family)
    workers = max_workers or os.cpu_count() or 1
    rows: dict[int, ComparisonRow] = {}

    def report(job: ComparisonJob, row: ComparisonRow) -> None:
        rows[job.index] = row
        if progress is not None:
            figure = f"gamma(29) {row.gamma_29:.5g}, gamma(20) {row.gamma_20:.5g}" if row.succeeded \
                else row.error.split(":")[0]
            progress(f"[{len(rows)}/{len(jobs)}] {job.case} q={job.internal_model_order} "
                     f"{job.variant.label}: {figure} ({row.wall_time:.1f} s)")

    if workers == 1:
        for job in jobs:
            report(job, run_comparison_job(job))
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_comparison_job, job): job for job in jobs}
            for future in concurrent.futures.as_completed(futures):
                report(futures[future], future.result())
    return Comparison(tuple(rows[index] for index in sorted(rows)))


def _colors(count: int) -> list:
    """Distinct colours for up to 20 designs (no greys: those are the baselines)."""
    from matplotlib import colormaps

    palette = colormaps["tab20"].colors
    order = [0, 2, 4, 6, 8, 10, 12, 16, 18, 1, 3, 5, 7, 9, 11, 13, 17, 19]
    return [palette[order[index % len(order)]] for index in range(count)]


def plot_comparison(case_name: str, internal_model_order: int, rows: Sequence[ComparisonRow],
                    units: str = "rad/s"):
    """Four panels for one case and q, every design overlaid.

    |Q| against 1/|W_TD| (dashed); |1 - Q| against 1/(gamma* |W_C|) (dashed, gamma*
    the best verified gamma of (29) among the designs); closed-loop |S| of (18)
    against 1/|W_SD| and |T| of (13) against 1/|W_T| (dashed); the output after a
    unit step input disturbance on the nominal loop, with the loop without DOB.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import control
    from matplotlib.figure import Figure


    case = load_case(case_name)
    q = internal_model_order
    inner = case.inner_loop_problem(q)
    closed = closed_loop_problem_of(case_name, q)
    low, high = inner.frequency_band(decades=1.5)
    omega = np.logspace(np.log10(low), np.log10(high), 1200)
    axis = omega / (2 * np.pi) if units == "Hz" else omega
    loop = closed.loop_gain(omega)
    figure = Figure(figsize=(12.0, 11.0), layout="constrained")
    panels = figure.subplot_mosaic([["q", "s"], ["cl", "t"], ["d", "d"]])
    ax_q, ax_s, ax_cl, ax_t, ax_d = (panels[key] for key in ("q", "s", "cl", "t", "d"))
    db = lambda values: 20 * np.log10(np.maximum(np.abs(values), 1e-300))
    best = max((row.gamma_29 for row in rows if row.gamma_29), default=None)
    ax_q.semilogx(axis, -db(inner.robustness.response(omega)), "k--", lw=1.3, label="1/|W_TD| (bound on |Q|)")
    if best:
        ax_s.semilogx(axis, -db(best * inner.performance.response(omega)), "k--", lw=1.3,
                      label=f"1/(gamma* |W_C|), gamma* = {best:.4g}")
    ax_cl.semilogx(axis, -db(case.sensitivity_weight(q)(1j * omega)), "k--", lw=1.3, label="1/|W_SD| (the (19) bound at gamma = 1)")
    ax_t.semilogx(axis, -db(case.uncertainty_weight(1j * omega)), "k--", lw=1.3, label="1/|W_T| (bound on |T|)")
    ax_cl.semilogx(axis, db(1.0 / (1.0 + loop)), "k:", lw=1.2, label="|S0| (no DOB)")
    ax_t.semilogx(axis, db(loop / (1.0 + loop)), "k:", lw=1.2, label="|T0| (no DOB)")
    duration = STEP_PERIODS * 2 * np.pi / closed.crossover_frequency()
    baseline = simulate_step_disturbance(DobLoop(case.nominal_plant, case.controller, None), duration)
    peaks = []
    colors = _colors(len(rows))
    for index, row in enumerate(rows):
        color = colors[index]
        q_filter = control.tf(list(row.numerator), list(row.denominator))
        coefficients = as_filter_coefficients(q_filter)
        label = f"{row.label} (n={row.order})"
        q_values = coefficients.response(omega)
        one_minus = coefficients.sensitivity_response(omega)
        ax_q.semilogx(axis, db(q_values), color=color, lw=1.1, label=label)
        ax_s.semilogx(axis, db(one_minus), color=color, lw=1.1, label=label)
        ax_cl.semilogx(axis, db(one_minus / (1.0 + loop)), color=color, lw=1.1, label=label)
        ax_t.semilogx(axis, db((loop + q_values) / (1.0 + loop)), color=color, lw=1.1, label=label)
        try:
            response = simulate_step_disturbance(
                DobLoop(case.nominal_plant, case.controller, q_filter), duration)
        except QconvexError:
            continue  # an ill-conditioned interconnection: the frequency panels still show it
        ax_d.plot(response.t, response.y, color=color, lw=1.1, label=label)
        peaks.append(float(np.max(np.abs(response.y))))
    extent = 1.3 * max(peaks) if peaks else float(np.max(np.abs(baseline.y)))
    ax_d.plot(baseline.t, baseline.y, "k:", lw=1.2,
              label=f"no DOB (peak {np.max(np.abs(baseline.y)):.3g}, may leave the axes)")
    ax_d.set_ylim(-extent, extent)
    ax_d.set_xlabel("time [s]")
    ax_d.set_ylabel("output y after a unit step\ninput disturbance (nominal Pn)")
    ax_d.grid(True, alpha=0.3)
    ax_d.legend(fontsize=7, loc="upper right", ncol=2)
    ax_q.set_ylabel("|Q| [dB]")
    ax_s.set_ylabel("|1 - Q| [dB]")
    ax_cl.set_ylabel("|S| = |1-Q| / |1+L| [dB]  (18)")
    ax_t.set_ylabel("|T| = |L+Q| / |1+L| [dB]  (13)")
    for ax in (ax_q, ax_s, ax_cl, ax_t):
        ax.set_xlabel(f"frequency [{units}]")
        ax.grid(True, which="both", alpha=0.3)
    ax_q.set_ylim(-80, 20)
    ax_s.set_ylim(-120, 20)
    ax_cl.set_ylim(-160, 20)
    ax_t.set_ylim(-80, 20)
    ax_q.legend(fontsize=7, loc="lower left")
    for ax in (ax_s, ax_cl, ax_t):  # the methods' legend is in the |Q| panel
        bounds = [line for line in ax.get_lines() if line.get_linestyle() in ("--", ":")]
        ax.legend(handles=bounds, fontsize=7, loc="lower right")
    figure.suptitle(f"{case.title}: q = {q}, methods compared (bounds dashed)")
    return figure
