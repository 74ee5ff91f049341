"""Result types shared by every design route: status, statistics, bracket, Design.

A :class:`Design` is what :func:`qconvex.design` returns, whatever the method: the
Q-filter as a python-control ``TransferFunction``, its independent
:class:`~qconvex.evaluation.Evaluation` (``design.gamma`` is the evaluator's
verified figure, never the optimiser's own), the optimiser's claimed gamma, the
bracket on the method's optimum, solver statistics and route-specific details.
Designs print as short tables, plot, and serialise to JSON and back: the dict form
of a design (format ``"qconvex.design"``) is written and read here
(:func:`design_to_dict`, :func:`design_from_dict`), the JSON text by
:mod:`qconvex.serialization`.  Route details are stored with their class name; every
subclass of :class:`RouteDetails` is known to the reader by that name
(:func:`detail_types`), and a class that renames a field keeps reading the old name
(``RouteDetails.renamed_fields``).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from enum import Enum
from typing import TYPE_CHECKING, Any, ClassVar, Mapping

import control
import numpy as np

from .errors import InvalidSpecError
from .evaluation import Evaluation
from .jsonable import from_jsonable, json_text, to_jsonable, weight_from_dict, weight_to_dict
from .plotting import plot_designs
from .problem import InnerLoopProblem
from .qfilter import FilterCoefficients, as_filter_coefficients
from .structure import Structure

if TYPE_CHECKING:  # pragma: no cover
    import matplotlib.figure

__all__ = ["Status", "GammaBracket", "SolverStatistics", "RouteDetails", "Design", "detail_types",
           "details_from_dict", "design_to_dict", "design_from_dict", "FORMAT_VERSION"]

#: Version of the ``"qconvex.design"`` dict format.
FORMAT_VERSION = 1
#: The route detail classes by class name (every subclass of RouteDetails).
_DETAIL_TYPES: dict[str, type] = {}


class Status(str, Enum):
    """How a search ended."""

    #: The search met its tolerance.
    CONVERGED = "converged"
    #: The iteration limit stopped the search; the best verified result is returned.
    ITERATION_LIMIT = "iteration_limit"
    #: The time limit stopped the search; the best verified result is returned.
    TIME_LIMIT = "time_limit"
    #: The solver could not make progress (inaccurate or stalled solves).
    STALLED = "stalled"
    #: No filter of the structure meets the robustness bound.
    INFEASIBLE = "infeasible"
    #: The solver failed outright.
    SOLVER_FAILED = "solver_failed"


@dataclass(frozen=True)
class GammaBracket:
    """What is known about the optimal gamma of a method's search.

    Attributes
    ----------
    lower : float
        A gamma achieved by a verified filter.
    upper : float or None
        An upper bound on the method's optimum (for example the gridded gamma of the
        last infeasible step), or None when the method gives none.
    """

    lower: float
    upper: float | None = None

    @property
    def relative_gap(self) -> float | None:
        """(upper - lower) / upper, or None without an upper bound."""
        if self.upper is None or self.upper == 0:
            return None
        return (self.upper - self.lower) / self.upper

    def __str__(self) -> str:
        upper = "unknown" if self.upper is None else f"{self.upper:.6g}"
        return f"[{self.lower:.6g}, {upper}]"


@dataclass(frozen=True)
class SolverStatistics:
    """Cost and outcome of a search.

    Attributes
    ----------
    wall_time : float
        Seconds spent in the route, verification excluded.
    n_solves : int
        Number of inner solves (convex programs, Riccati syntheses, or filter
        evaluations for the classical tuning).
    n_iterations : int
        Number of outer iterations (gamma steps, scan points, pole updates).
    status : Status
        How the search ended.
    message : str
        Details on the status.
    warnings : tuple of str
        Warnings the solvers issued during the search (e.g. cvxpy's "Solution may
        be inaccurate" for a solve the search then discarded or cross-checked), each
        once with its count; they are kept here instead of reaching the console.
    """

    wall_time: float
    n_solves: int
    n_iterations: int
    status: Status
    message: str = ""
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True)
class RouteDetails:
    """Base class of the route-specific details stored in a Design.

    Subclasses are known to the JSON reader by their class name
    (:func:`detail_types`); ``renamed_fields`` maps a field name written by an
    earlier version to its current name.
    """

    renamed_fields: ClassVar[Mapping[str, str]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        _DETAIL_TYPES[cls.__name__] = cls

    def rows(self) -> list[tuple[str, str]]:
        """(name, value) rows for :meth:`Design.summary`."""
        rows = []
        for item in fields(self):
            value = getattr(self, item.name)
            if isinstance(value, tuple) and len(value) > 6:
                continue  # long paths go to plots and JSON, not the summary
            rows.append((item.name.replace("_", " "), _format(value)))
        return rows


def _format(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_format(v) for v in value) + ")"
    if isinstance(value, complex):
        return f"{value:.4g}"
    return str(value)


@dataclass(frozen=True, repr=False)
class Design:
    """A designed Q-filter with its verified performance.

    Attributes
    ----------
    method : str
        The route that produced it (``"binomial"``, ``"butterworth"``, ...).
    structure : Structure
        The Omega(n, k, q) of the returned filter: the requested one, except for the
        full-order H-infinity filter, whose n is its own order (7 for n = 5 asked on
        a generalised plant of order 7).
    q_filter : control.TransferFunction
        Q = M / N with a_i = b_i exactly for i <= q and relative degree exactly k.
    evaluation : Evaluation
        Independent evaluation on continuous frequency (:func:`qconvex.evaluate`).
    statistics : SolverStatistics
        Time, number of solves, status.
    bracket : GammaBracket
        What the route knows about its own optimum.
    claimed_gamma : float or None
        The optimiser's own figure (gridded or Riccati gamma) before verification.
    details : RouteDetails
        Route-specific information (bandwidth, grid size, gamma path, ...).
    problem : InnerLoopProblem
        The problem it was designed for.
    requested_structure : Structure or None
        The Omega(n, k, q) asked for, when it differs from ``structure`` (else None).
    """

    method: str
    structure: Structure
    q_filter: control.TransferFunction
    evaluation: Evaluation
    statistics: SolverStatistics
    bracket: GammaBracket
    claimed_gamma: float | None
    details: RouteDetails
    problem: InnerLoopProblem = field(compare=False)
    requested_structure: Structure | None = field(default=None, kw_only=True)

    @property
    def gamma(self) -> float:
        """The verified gamma of (29), from the independent evaluation."""
        return self.evaluation.gamma

    @property
    def robustness_norm(self) -> float:
        """||W_TD Q||_inf."""
        return self.evaluation.robustness_norm

    @property
    def is_discrete(self) -> bool:
        """False: a continuous-time Q (:class:`qconvex.sampled.SampledDesign` says True)."""
        return False

    @property
    def sampling_time(self) -> float | None:
        """None for a continuous-time Q (Ts in seconds for a sampled design)."""
        return None

    @property
    def status(self) -> Status:
        """The search status."""
        return self.statistics.status

    @property
    def coefficients(self) -> FilterCoefficients:
        """Ascending numerator and denominator coefficients (b_i, a_i of (2))."""
        return as_filter_coefficients(self.q_filter)

    @property
    def sensitivity(self) -> control.TransferFunction:
        """1 - Q = (N - M) / N, formed from the coefficients (exact zeros at s = 0)."""
        return self.coefficients.sensitivity_transfer_function()

    @property
    def q_state_space(self) -> control.StateSpace:
        """Q as a python-control StateSpace."""
        return control.ss(self.q_filter)

    def summary(self) -> str:
        """A short table: method, structure, verified gamma, norms, solver statistics."""
        claimed = "-" if self.claimed_gamma is None else f"{self.claimed_gamma:.6g}"
        rows = [("method", self.method), ("structure", str(self.structure))]
        if self.requested_structure is not None:
            rows.append(("requested structure", f"{self.requested_structure} (n = "
                         f"{self.requested_structure.order} not honoured: "
                         f"the filter has order {self.structure.order})"))
        rows += [
            ("gamma (verified)", f"{self.gamma:.6g}"),
            ("gamma (claimed by solver)", claimed),
            ("bracket", str(self.bracket)),
            ("||W_TD Q||_inf", f"{self.robustness_norm:.6g}"),
            ("status", self.statistics.status.value),
            ("time", f"{self.statistics.wall_time:.3g} s"),
            ("solves / iterations", f"{self.statistics.n_solves} / {self.statistics.n_iterations}"),
        ]
        rows += self.details.rows()
        if self.statistics.message:
            rows.append(("message", self.statistics.message))
        for text in self.statistics.warnings:
            rows.append(("solver warning", text))
        width = max(len(name) for name, _ in rows)
        return "\n".join(f"{name:<{width}}  {value}" for name, value in rows)

    def __repr__(self) -> str:
        return (f"Design(method={self.method!r}, structure={self.structure}, "
                f"gamma={self.gamma:.6g}, status={self.statistics.status.value!r})")

    def __str__(self) -> str:
        return self.summary()

    def to_dict(self) -> dict:
        """A JSON-ready dict (see :func:`design_to_dict`)."""
        return design_to_dict(self)

    def to_json(self, path: str | None = None) -> str:
        """The design as JSON text; also written to ``path`` when given.

        Parameters
        ----------
        path : str, optional
            File to write the text to (with a final newline).
        """
        return json_text(design_to_dict(self), path)

    @classmethod
    def from_dict(cls, data: dict) -> "Design":
        """Rebuild a Design from :meth:`to_dict` output (bit-exact coefficients).

        Parameters
        ----------
        data : dict
            The dict from :meth:`to_dict`.
        """
        return design_from_dict(data)

    def plot(self, ax: Any = None, frequencies: Any = None) -> "matplotlib.figure.Figure":
        """Bode magnitude of |Q| and |1 - Q| against their bounds (dashed).

        Parameters
        ----------
        ax : pair of matplotlib Axes, optional
            Axes for |Q| and |1 - Q|; a new figure is made when omitted.
        frequencies : array_like, optional
            Frequencies in rad/s.

        See :func:`qconvex.plotting.plot_designs`.
        """
        return plot_designs([self], ax=ax, frequencies=frequencies)


def finite_or_none(value: float | None) -> float | None:
    """``value`` if finite, else None (used for optional bounds)."""
    if value is None or not math.isfinite(value):
        return None
    return float(value)


def detail_types() -> dict[str, type[RouteDetails]]:
    """The route detail classes known to the reader, by class name.

    Examples
    --------
    >>> {"RouteDetails", "SocpDetails", "HinfDetails", "ClassicalDetails"} <= set(detail_types())
    True
    """
    return {"RouteDetails": RouteDetails, **_DETAIL_TYPES}


def details_from_dict(data: Mapping[str, Any]) -> RouteDetails:
    """Route details from their dict form (``{"type": class name, field: value, ...}``).

    Parameters
    ----------
    data : mapping
        The ``"details"`` entry of a stored design (parsed JSON).

    Returns
    -------
    RouteDetails
        Of the stored class (RouteDetails for an unknown name), with the stored
        values; fields renamed since the file was written are read under their
        current names, fields the class no longer has are dropped.
    """
    values = dict(from_jsonable(dict(data)))
    details_class = detail_types().get(values.pop("type"), RouteDetails)
    for old, new in details_class.renamed_fields.items():
        if old in values and new not in values:
            values[new] = values.pop(old)
    known = {f.name for f in dataclasses.fields(details_class)}
    return details_class(**{k: v for k, v in values.items() if k in known})


def design_to_dict(design: Design) -> dict:
    """A JSON-ready dict of a design, its problem and its evaluation.

    Parameters
    ----------
    design : Design
        The design.

    Returns
    -------
    dict
        Format ``"qconvex.design"``: the coefficients (shortest round-trip floats,
        so a_i = b_i survives), the figures, the route details with their class name
        and the weights.

    See Also
    --------
    design_from_dict : the inverse.
    """
    transfer = design.q_filter
    return {
        "format": "qconvex.design",
        "version": FORMAT_VERSION,
        "method": design.method,
        "structure": to_jsonable(design.structure),
        **({} if design.requested_structure is None else
           {"requested_structure": to_jsonable(design.requested_structure)}),
        "q_filter": {
            "numerator": to_jsonable(np.asarray(transfer.num[0][0], dtype=float)),
            "denominator": to_jsonable(np.asarray(transfer.den[0][0], dtype=float)),
            "order": "descending powers of s",
        },
        "gamma": to_jsonable(design.gamma),
        "claimed_gamma": to_jsonable(design.claimed_gamma),
        "bracket": to_jsonable(design.bracket),
        "statistics": to_jsonable(design.statistics),
        "evaluation": to_jsonable(design.evaluation),
        "details": {"type": type(design.details).__name__, **to_jsonable(design.details)},
        "problem": {
            "performance_weight": weight_to_dict(design.problem.performance_weight),
            "robustness_weight": weight_to_dict(design.problem.robustness_weight),
        },
    }


def design_from_dict(data: dict) -> Design:
    """Rebuild a :class:`Design` from :func:`design_to_dict` output.

    Parameters
    ----------
    data : dict
        The dict written by :func:`design_to_dict` (or parsed from its JSON).

    Returns
    -------
    Design
        With bit-identical filter coefficients; the evaluation, statistics and
        details are restored as stored (not recomputed).

    Raises
    ------
    InvalidSpecError
        If the dict is not a qconvex design of a known format version (a ``ValueError``).
    """
    if data.get("format") != "qconvex.design" or data.get("version") != FORMAT_VERSION:
        raise InvalidSpecError(
            f"not a qconvex design (format={data.get('format')!r}, version={data.get('version')!r}); "
            f"expected format 'qconvex.design' version {FORMAT_VERSION}"
        )
    problem = InnerLoopProblem(
        weight_from_dict(data["problem"]["performance_weight"]),
        weight_from_dict(data["problem"]["robustness_weight"]),
    )
    q = data["q_filter"]
    q_filter = control.tf(list(from_jsonable(q["numerator"])), list(from_jsonable(q["denominator"])))
    statistics = from_jsonable(data["statistics"])
    statistics["status"] = Status(statistics["status"])
    statistics["warnings"] = tuple(statistics.get("warnings", ()))
    details = details_from_dict(data["details"])
    bracket = from_jsonable(data["bracket"])
    return Design(
        method=data["method"],
        structure=Structure(**data["structure"]),
        q_filter=q_filter,
        evaluation=Evaluation(**from_jsonable(data["evaluation"])),
        statistics=SolverStatistics(**statistics),
        bracket=GammaBracket(**bracket),
        claimed_gamma=from_jsonable(data["claimed_gamma"]),
        details=details,
        problem=problem,
        requested_structure=(Structure(**data["requested_structure"])
                             if data.get("requested_structure") else None),
    )
