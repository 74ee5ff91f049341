"""Command-line interface of qconvex.

* ``qconvex demo``: the README's main job.  Designs Q-filters for the built-in
  two-inertia robot joint by every available method, for internal-model orders
  q = 0, 1, 2, prints a comparison table of the verified gamma of (29) and writes a
  Bode-magnitude figure.
* ``qconvex design SPEC.toml``: one design from a TOML spec (:mod:`qconvex.spec`);
  prints its summary and writes JSON and a figure.
* ``qconvex sweep SPEC.toml``: an ablation sweep (:mod:`qconvex.sweep`); prints the
  table and writes CSV/JSON/Markdown.
* ``qconvex compare --case all``: every method on the built-in cases
  (:mod:`qconvex.compare`); writes comparison.md/.csv/.json and one figure per case.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Sequence

from .cases import CASE_NAMES, load_case
from .pipeline import ROUTES, available_methods, design
from .errors import InvalidSpecError, QconvexError
from .plotting import plot_designs
from .results import Design
from .structure import Structure

__all__ = ["main", "demo_designs", "format_table"]

#: Order above n = k + q used by methods with free numerator coefficients in the demo.
DEMO_EXTRA_ORDER = 2


def demo_structure(method: str, relative_degree: int, internal_model_order: int) -> Structure:
    """The structure the demo uses for a method: n = k + q for classical filters."""
    extra = 0 if ROUTES[method].requires_classical_structure else DEMO_EXTRA_ORDER
    k, q = relative_degree, internal_model_order
    return Structure(k + q + extra, k, q)


def demo_designs(case_name: str, orders: Sequence[int], methods: Sequence[str]) -> tuple[list[Design], list[str]]:
    """Design every method for every q; return the designs and the failures (as text)."""
    case = load_case(case_name)
    designs: list[Design] = []
    failures: list[str] = []
    for q in orders:
        problem = case.inner_loop_problem(q)
        for method in methods:
            structure = demo_structure(method, case.relative_degree, q)
            try:
                designs.append(design(problem, structure, method=method))
            except QconvexError as error:
                failures.append(f"{method} {structure}: {type(error).__name__}: {error}")
    return designs, failures


def format_table(designs: Sequence[Design]) -> str:
    """A Markdown table of designs: verified gamma, norms, bandwidth, time, status."""
    header = ("method", "structure", "gamma (verified)", "gamma (claimed)", "||W_TD Q||",
              "-3 dB bw [rad/s]", "time [s]", "solves", "status")
    rows = [header]
    for item in designs:
        claimed = "-" if item.claimed_gamma is None else f"{item.claimed_gamma:.5g}"
        rows.append((
            item.method, str(item.structure), f"{item.gamma:.5g}", claimed,
            f"{item.robustness_norm:.5g}", f"{item.coefficients.bandwidth():.4g}",
            f"{item.statistics.wall_time:.3f}", str(item.statistics.n_solves),
            item.statistics.status.value,
        ))
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    lines = ["| " + " | ".join(cell.ljust(w) for cell, w in zip(row, widths)) + " |" for row in rows]
    lines.insert(1, "|" + "|".join("-" * (w + 2) for w in widths) + "|")
    return "\n".join(lines)


def _demo(args: argparse.Namespace) -> int:
    from matplotlib.figure import Figure

    methods = args.methods or list(available_methods())
    unknown = sorted(set(methods) - set(available_methods()))
    if unknown:
        print(f"unknown method(s) {unknown}; available: {list(available_methods())}", file=sys.stderr)
        return 2
    orders = args.internal_model_orders
    case = load_case(args.case)
    print(f"qconvex demo: {case.title}")
    print(f"problem (29) with W_C = {case.performance_margin:g} (w_s/s)^(q+1), W_TD from (23); "
          f"relative degree k = {case.relative_degree}\n")
    designs, failures = demo_designs(args.case, orders, methods)
    print(format_table(designs))
    for failure in failures:
        print(f"failed: {failure}")
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    figure = Figure(figsize=(5.0 * len(orders), 7.0), layout="constrained")
    axes = figure.subplots(2, len(orders), sharex="col", squeeze=False)
    for column, q in enumerate(orders):
        group = [item for item in designs if item.structure.internal_model_order == q]
        if group:
            plot_designs(group, ax=(axes[0, column], axes[1, column]))
            axes[0, column].set_title(f"q = {q}")
    figure.suptitle(f"{case.title}: Q-filters against the bounds of (29)")
    path = output / f"{args.case}_bode.png"
    figure.savefig(path, dpi=120)
    print(f"\nwrote {path}")
    return 0 if designs else 1


def _design(args: argparse.Namespace) -> int:
    from .spec import load_design_spec

    try:
        spec = load_design_spec(args.spec)
        result = design(spec.problem, spec.structure, method=spec.method, **spec.options)
    except InvalidSpecError as error:
        print(f"invalid spec {args.spec}: {error}", file=sys.stderr)
        return 2
    except TypeError as error:  # an option the route does not take
        print(f"invalid spec {args.spec}: [options] {error}", file=sys.stderr)
        return 2
    except QconvexError as error:
        print(f"design failed: {type(error).__name__}: {error}", file=sys.stderr)
        return 1
    print(result.summary())
    json_path = args.json or spec.json_path or str(Path(args.spec).with_suffix(".design.json"))
    figure_path = args.figure or spec.figure_path or str(Path(args.spec).with_suffix(".design.png"))
    result.to_json(json_path)
    result.plot().savefig(figure_path, dpi=120)
    print(f"\nwrote {json_path}\nwrote {figure_path}")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import load_sweep_spec, sweep

    try:
        spec, output = load_sweep_spec(args.spec)
        table = sweep(spec, parallel=not args.serial, max_workers=args.workers)
    except InvalidSpecError as error:
        print(f"invalid spec {args.spec}: {error}", file=sys.stderr)
        return 2
    print(table.to_markdown())
    base = Path(args.spec).with_suffix("")
    csv_path = args.csv or output.get("csv") or f"{base}.sweep.csv"
    table.to_csv(csv_path)
    written = [csv_path]
    json_path = args.json or output.get("json")
    if json_path:
        table.to_json(json_path)
        written.append(json_path)
    print("\n" + "\n".join(f"wrote {path}" for path in written))
    return 0


def _compare(args: argparse.Namespace) -> int:
    from .compare import DEFAULT_VARIANTS, compare

    cases = list(CASE_NAMES) if "all" in args.case else args.case
    unknown = sorted(set(cases) - set(CASE_NAMES))
    if unknown:
        print(f"unknown case(s) {unknown}; choose from {list(CASE_NAMES)} or 'all'", file=sys.stderr)
        return 2
    variants = DEFAULT_VARIANTS
    if args.methods:
        labels = [variant.label for variant in DEFAULT_VARIANTS]
        missing = sorted(set(args.methods) - set(labels))
        if missing:
            print(f"unknown method label(s) {missing}; choose from {labels}", file=sys.stderr)
            return 2
        variants = tuple(v for v in DEFAULT_VARIANTS if v.label in args.methods)
    started = time.perf_counter()
    result = compare(cases, args.internal_model_orders, variants, order_offset=args.order_offset,
                     time_limit=args.time_limit, plant_family=args.plant_family,
                     max_workers=args.workers, progress=print)
    paths = result.write(args.output)
    print("\n" + result.to_markdown())
    print("\n".join(f"wrote {path}" for path in paths))
    print(f"compare finished in {time.perf_counter() - started:.1f} s")
    return 0 if any(row.succeeded for row in result.rows) else 1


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
    demo.set_defaults(handler=_demo)
    one = commands.add_parser("design", help="one design from a TOML spec file")
    one.add_argument("spec", help="TOML spec (see qconvex.spec)")
    one.add_argument("--json", default=None, help="where to write the design JSON")
    one.add_argument("--figure", default=None, help="where to write the Bode figure")
    one.set_defaults(handler=_design)
    many = commands.add_parser("sweep", help="an ablation sweep from a TOML spec file")
    many.add_argument("spec", help="TOML spec (fields of qconvex.sweep.SweepSpec)")
    many.add_argument("--csv", default=None, help="where to write the CSV table")
    many.add_argument("--json", default=None, help="where to write the JSON table")
    many.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    many.add_argument("--serial", action="store_true", help="run in this process, no worker pool")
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
    versus.set_defaults(handler=_compare)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``qconvex`` console script."""
    args = build_parser().parse_args(argv)
    return args.handler(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
