"""Command-line interface of qconvex.

* ``qconvex demo``: the README's main job.  Designs Q-filters for the built-in
  two-inertia robot joint by every available method, for internal-model orders
  q = 0, 1, 2, prints a comparison table of the verified gamma of (29) and writes a
  Bode-magnitude figure.
* ``qconvex design SPEC.toml``: one design from a TOML spec (:mod:`qconvex.spec`);
  prints its summary and writes JSON and a figure into the working directory (or
  ``--output``).
* ``qconvex sweep SPEC.toml``: an ablation sweep (:mod:`qconvex.sweep`); prints the
  table and writes CSV/JSON; ``--store`` streams the rows to a JSON-lines file and
  resumes an interrupted sweep.
* ``qconvex compare --case all``: every method on the built-in cases
  (:mod:`qconvex.compare`); writes comparison.md/.csv/.json and one figure per case.

Exit codes: 0 success, 1 no design was found (the search errors: infeasible, solver
failure, time limit), 2 a user error (a bad argument, spec, option, weight or
structure: one line on stderr naming the value, the rule and the fix, no
traceback; also when the error is raised in a worker process), 130 interrupted.
Progress bars go to stderr, only when it is a terminal and ``--quiet`` is not given.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Sequence

from .cases import CASE_NAMES, load_case
from .errors import (USER_ERRORS, InfeasibleError, InvalidOptionError, InvalidSpecError, QconvexError,
                     SolverError, TimeLimitError, UnknownOptionError, did_you_mean)
from .pipeline import ROUTES, available_methods, design
from .plotting import plot_design_grid
from .progress import ProgressBar
from .results import Design
from .structure import Structure
from .workers import run_in_pool, worker_count

__all__ = ["main", "demo_designs", "format_table", "EXIT_OK", "EXIT_NO_DESIGN", "EXIT_USAGE",
           "EXIT_INTERRUPTED"]

#: Exit code of a successful command.
EXIT_OK = 0
#: Exit code when no design was found (infeasible, solver failure, time limit).
EXIT_NO_DESIGN = 1
#: Exit code of a user error (bad argument, spec, option, weight or structure).
EXIT_USAGE = 2
#: Exit code after Ctrl-C (128 + SIGINT).
EXIT_INTERRUPTED = 130
#: The errors of a search that found no design (exit 1, not a user error).
SEARCH_ERRORS = (InfeasibleError, SolverError, TimeLimitError)

#: Order above n = k + q used by methods with free numerator coefficients in the demo.
DEMO_EXTRA_ORDER = 2


def demo_structure(method: str, relative_degree: int, internal_model_order: int) -> Structure:
    """The structure the demo uses for a method: n = k + q for classical filters."""
    extra = 0 if ROUTES[method].requires_classical_structure else DEMO_EXTRA_ORDER
    k, q = relative_degree, internal_model_order
    return Structure(k + q + extra, k, q)


def _demo_job(job: tuple[str, int, str]) -> Design | str:
    """One design of the demo, (case, q, method): the Design, or its failure as text."""
    case_name, q, method = job
    case = load_case(case_name)
    structure = demo_structure(method, case.relative_degree, q)
    try:
        return design(case.inner_loop_problem(q), structure, method=method)
    except QconvexError as error:
        return f"{method} {structure}: {type(error).__name__}: {error}"


def demo_designs(case_name: str, orders: Sequence[int], methods: Sequence[str],
                 progress: bool | None = None, max_workers: int | None = None
                 ) -> tuple[list[Design], list[str]]:
    """Design every method for every q; return the designs and the failures (as text).

    The designs are independent and deterministic: they run in ``max_workers`` worker
    processes (default: all cores; 1 runs them in this process, one after the other),
    and the lists come in the same order either way (q, then method).  The largest q
    is submitted first, since its designs take longest.  ``progress`` draws a bar on
    stderr (default: only when stderr is a terminal).
    """
    workers = worker_count(max_workers)
    jobs = [(case_name, q, method) for q in orders for method in methods]
    workers = min(workers, len(jobs))
    outcomes: dict[int, Design | str] = {}
    with ProgressBar(len(jobs), "demo", enabled=progress) as bar:
        if workers <= 1:
            for index, job in enumerate(jobs):
                outcomes[index] = _demo_job(job)
                bar.update(f"{job[2]} q={job[1]}")
        else:
            order = sorted(range(len(jobs)), key=lambda index: -jobs[index][1])

            def finished(position: int, outcome: Design | str) -> None:
                index = order[position]
                outcomes[index] = outcome
                bar.update(f"{jobs[index][2]} q={jobs[index][1]}")

            run_in_pool(_demo_job, [jobs[index] for index in order], workers, finished)
    ordered = [outcomes[index] for index in range(len(jobs))]
    return ([item for item in ordered if isinstance(item, Design)],
            [item for item in ordered if isinstance(item, str)])


#: Footnote of a table row whose filter has another order than the one asked.
ORDER_NOTE = ("* order of the returned filter differs from the n asked: the full-order "
              "H-infinity synthesis returns the order of its generalised plant "
              "(method='hinf', reduce_order=True gives order n)")


def format_table(designs: Sequence[Design]) -> str:
    """A Markdown table of designs: structure and order of the returned filter, verified
    gamma, norms, bandwidth, time, status; "n/a" (with a footnote) where a column does
    not apply."""
    header = ("method", "structure", "order", "gamma (verified)", "gamma (claimed)", "||W_TD Q||",
              "-3 dB bw [rad/s]", "time [s]", "solves", "status")
    rows = [header]
    notes: list[str] = []
    for item in designs:
        if item.claimed_gamma is None:
            claimed = "n/a†"
            note = "† the classical filters are tuned by the verified gamma itself: no solver claim"
            if note not in notes:
                notes.append(note)
        else:
            claimed = f"{item.claimed_gamma:.5g}"
        order = str(item.structure.order)
        if item.requested_structure is not None:
            order = f"{item.structure.order}* (asked {item.requested_structure.order})"
            if ORDER_NOTE not in notes:
                notes.append(ORDER_NOTE)
        rows.append((
            item.method, str(item.structure), order, f"{item.gamma:.5g}", claimed,
            f"{item.robustness_norm:.5g}", f"{item.coefficients.bandwidth():.4g}",
            f"{item.statistics.wall_time:.3f}", str(item.statistics.n_solves),
            item.statistics.status.value,
        ))
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    lines = ["| " + " | ".join(cell.ljust(w) for cell, w in zip(row, widths)) + " |" for row in rows]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines + ([""] + notes if notes else []))


def _check_methods(methods: Sequence[str]) -> list[str]:
    """The canonical names of ``methods`` (case-insensitive), or a user error."""
    names = []
    for method in methods:
        if method.strip().lower() not in ROUTES:
            raise InvalidOptionError(
                f"unknown method(s) {[method]}{did_you_mean(method, ROUTES)}; available: "
                f"{list(available_methods())}")
        names.append(method.strip().lower())
    return names


def _demo(args: argparse.Namespace) -> int:
    methods = _check_methods(args.methods or list(available_methods()))
    orders = args.internal_model_orders
    case = load_case(args.case)
    print(f"qconvex demo: {case.title}")
    print(f"problem (29) with W_C = {case.performance_margin:g} (w_s/s)^(q+1), W_TD from (23); "
          f"relative degree k = {case.relative_degree}\n", flush=True)
    designs, failures = demo_designs(args.case, orders, methods, progress=_progress(args),
                                     max_workers=args.workers)
    print(format_table(designs))
    for failure in failures:
        print(f"failed: {failure}")
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    groups = [(f"q = {q}", [item for item in designs if item.structure.internal_model_order == q])
              for q in orders]
    figure = plot_design_grid([(title, group) for title, group in groups if group],
                              title=f"{case.title}: Q-filters against the bounds of (29)")
    path = output / f"{args.case}_bode.png"
    figure.savefig(path, dpi=120)
    print(f"\nwrote {path}")
    return EXIT_OK if designs else EXIT_NO_DESIGN


def _progress(args: argparse.Namespace) -> bool | None:
    """False with --quiet, else None (a bar only when stderr is a terminal)."""
    return False if getattr(args, "quiet", False) else None


def _output_path(explicit: str | None, from_spec: str | None, default_name: str,
                 output: str | None) -> Path:
    """Where ``qconvex design`` writes a file: --json/--figure as given; else the
    spec's [output] path or the default name, inside --output (or the working
    directory)."""
    if explicit:
        return Path(explicit)
    folder = Path(output) if output else Path.cwd()
    return folder / (from_spec or default_name)


def _design(args: argparse.Namespace) -> int:
    from .spec import load_design_spec

    try:
        spec = load_design_spec(args.spec)
    except InvalidSpecError as error:
        raise InvalidSpecError(f"invalid spec {args.spec}: {error}") from error
    try:
        result = design(spec.problem, spec.structure, method=spec.method, **spec.options)
    except (UnknownOptionError, InvalidOptionError) as error:
        raise InvalidSpecError(f"invalid spec {args.spec}: [options] {error}") from error
    print(result.summary())
    stem = Path(args.spec).stem
    json_path = _output_path(args.json, spec.json_path, f"{stem}.design.json", args.output)
    figure_path = _output_path(args.figure, spec.figure_path, f"{stem}.design.png", args.output)
    for path in (json_path, figure_path):
        path.parent.mkdir(parents=True, exist_ok=True)
    result.to_json(str(json_path))
    result.plot().savefig(figure_path, dpi=120)
    print(f"\nwrote {json_path}\nwrote {figure_path}")
    return EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import load_sweep_spec, sweep

    try:
        spec, output = load_sweep_spec(args.spec)
    except InvalidSpecError as error:
        raise InvalidSpecError(f"invalid spec {args.spec}: {error}") from error
    started = time.perf_counter()
    try:
        table = sweep(spec, parallel=not args.serial, max_workers=args.workers, store=args.store,
                      progress=_progress(args))
    except KeyboardInterrupt:
        if args.store:
            print(f"qconvex sweep: interrupted; the finished rows are in {args.store}: run the "
                  "same command again to resume", file=sys.stderr)
        raise
    print(table.to_markdown())
    folder = Path(args.output) if args.output else Path.cwd()
    stem = Path(args.spec).stem
    csv_path = Path(args.csv) if args.csv else folder / output.get("csv", f"{stem}.sweep.csv")
    written = [csv_path]
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(str(csv_path))
    json_path = args.json or (str(folder / output["json"]) if output.get("json") else None)
    if json_path:
        table.to_json(json_path)
        written.append(Path(json_path))
    resumed = f", {table.resumed} taken from {args.store}" if table.resumed else ""
    print(f"\n{len(table.rows)} rows{resumed}, {time.perf_counter() - started:.1f} s")
    print("\n".join(f"wrote {path}" for path in written))
    return EXIT_OK


def _compare(args: argparse.Namespace) -> int:
    from .compare import DEFAULT_VARIANTS, compare

    cases = list(CASE_NAMES) if "all" in args.case else args.case
    unknown = sorted(set(cases) - set(CASE_NAMES))
    if unknown:
        raise InvalidOptionError(f"unknown case(s) {unknown}{did_you_mean(unknown[0], CASE_NAMES)}; "
                                 f"choose from {list(CASE_NAMES)} or 'all'")
    variants = DEFAULT_VARIANTS
    if args.methods:
        labels = [variant.label for variant in DEFAULT_VARIANTS]
        missing = sorted(set(args.methods) - set(labels))
        if missing:
            raise InvalidOptionError(f"unknown method label(s) {missing}{did_you_mean(missing[0], labels)}; "
                                     f"choose from {labels}")
        variants = tuple(v for v in DEFAULT_VARIANTS if v.label in args.methods)
    started = time.perf_counter()
    result = compare(cases, args.internal_model_orders, variants, order_offset=args.order_offset,
                     time_limit=args.time_limit, plant_family=args.plant_family,
                     max_workers=args.workers, progress=None if args.quiet else print,
                     progress_bar=_progress(args), figures=Path(args.output) / "figures")
    paths = result.write(args.output, figures=False) + list(result.figure_paths)
    print("\n" + result.to_markdown())
    print("\n".join(f"wrote {path}" for path in paths))
    print(f"compare finished in {time.perf_counter() - started:.1f} s")
    return EXIT_OK if any(row.succeeded for row in result.rows) else EXIT_NO_DESIGN


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``qconvex`` command."""
    parser = argparse.ArgumentParser(prog="qconvex", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    demo = commands.add_parser("demo", help="design Q-filters for a built-in case by every method")
    demo.add_argument("--case", default="two_inertia_joint", choices=CASE_NAMES)
    demo.add_argument("--output", default="qconvex-demo", help="directory for the figure")
    demo.add_argument("--internal-model-orders", type=int, nargs="+", default=[0, 1, 2],
                      metavar="Q", help="internal-model orders q to design for")
    demo.add_argument("--methods", nargs="+", default=None, metavar="METHOD",
                      help=f"methods to run (default: all of {list(available_methods())})")
    demo.add_argument("--workers", type=int, default=None,
                      help="worker processes (default: all cores; 1 runs in this process)")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(handler=_demo)
    one = commands.add_parser("design", help="one design from a TOML spec file")
    one.add_argument("spec", help="TOML spec (see qconvex.spec)")
    one.add_argument("--output", default=None,
                     help="directory for the JSON and the figure (default: the working directory)")
    one.add_argument("--json", default=None, help="where to write the design JSON (a file path)")
    one.add_argument("--figure", default=None, help="where to write the Bode figure (a file path)")
    one.set_defaults(handler=_design)
    many = commands.add_parser("sweep", help="an ablation sweep from a TOML spec file")
    many.add_argument("spec", help="TOML spec (fields of qconvex.sweep.SweepSpec)")
    many.add_argument("--output", default=None,
                      help="directory for the tables (default: the working directory)")
    many.add_argument("--csv", default=None, help="where to write the CSV table")
    many.add_argument("--json", default=None, help="where to write the JSON table")
    many.add_argument("--store", default=None, metavar="FILE.jsonl",
                      help="stream rows to this JSON-lines file; rows already in it are not run "
                           "again (resume an interrupted sweep)")
    many.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    many.add_argument("--serial", action="store_true", help="run in this process, no worker pool")
    many.add_argument("--quiet", action="store_true", help="no progress bar")
    many.set_defaults(handler=_sweep)
    versus = commands.add_parser("compare", help="every method on the built-in cases, with a report")
    versus.add_argument("--case", nargs="+", default=["all"], metavar="CASE",
                        help=f"case names or 'all' (default): {list(CASE_NAMES)}")
    versus.add_argument("--output", default="qconvex-compare", help="directory for the report")
    versus.add_argument("--internal-model-orders", type=int, nargs="+", default=None, metavar="Q",
                        help="internal-model orders q (default 0 1)")
    versus.add_argument("--methods", nargs="+", default=None, metavar="LABEL",
                        help="variant labels to run (default: all)")
    versus.add_argument("--order-offset", type=int, default=2, help="n - k - q of fixed-order methods")
    versus.add_argument("--time-limit", type=float, default=60.0, help="seconds per design")
    versus.add_argument("--plant-family", action="store_true",
                        help="also check stability over each case's perturbation set")
    versus.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    versus.add_argument("--quiet", action="store_true", help="no progress bar, no per-design lines")
    versus.set_defaults(handler=_compare)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qconvex`` console script.

    Returns the exit code (see the module notes): a user error is one line on stderr
    and code 2, a design that was not found one line and code 1, never a traceback
    for an error qconvex raises on purpose (in this process or in a worker).
    """
    args = build_parser().parse_args(argv)
    command = f"qconvex {args.command}"
    try:
        return args.handler(args)
    except SEARCH_ERRORS as error:
        _error_line(f"{command}: no design: {type(error).__name__}: {error}")
        return EXIT_NO_DESIGN
    except USER_ERRORS as error:
        _error_line(f"{command}: error: {error}")
        return EXIT_USAGE
    except QconvexError as error:  # any other deliberate error is about the input
        _error_line(f"{command}: error: {type(error).__name__}: {error}")
        return EXIT_USAGE
    except OSError as error:  # a path that cannot be read or written
        where = f" {error.filename!r}" if error.filename else ""
        _error_line(f"{command}: error: cannot use{where}: {error.strerror or error}; "
                    "give a path that exists and is writable")
        return EXIT_USAGE
    except KeyboardInterrupt:
        _error_line(f"{command}: interrupted")
        return EXIT_INTERRUPTED


def _error_line(text: str) -> None:
    """Print an error as one line on stderr (messages may span lines)."""
    print(" ".join(text.split()), file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
