"""The result of a sampled design: a :class:`qconvex.Design` that is discrete.

A :class:`SampledDesign` is what ``qconvex.design(problem, ...)`` returns for a
:class:`~qconvex.sampled.SampledProblem`.  It is a :class:`qconvex.Design` (same
fields, same verified ``gamma``, same summary table) with

* ``q_filter``: Q(z) as a python-control ``TransferFunction`` with ``dt = Ts``
  (z-coefficients correctly rounded from the exact image of the delta form);
* ``delta_filter``: the :class:`~qconvex.sampled.DeltaFilter` it was designed as
  (ascending delta coefficients, a_i = b_i exact for i <= q), also returned by
  ``coefficients``;
* ``is_discrete`` True, ``sampling_time`` Ts, and an ``evaluation`` that is a
  :class:`~qconvex.sampled.SampledEvaluation` (frequencies on the unit circle).

It serialises to JSON and back with the delta coefficients bit for bit
(:func:`sampled_design_to_dict`, format ``"qconvex.sampled_design"``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import control
import numpy as np

from ..jsonable import from_jsonable, json_text, to_jsonable, weight_from_dict, weight_to_dict
from ..plotting import plot_designs
from ..qfilter import FilterCoefficients
from ..results import Design, GammaBracket, SolverStatistics, Status, details_from_dict
from ..structure import Structure
from .delta import DeltaFilter
from .evaluation import SampledEvaluation
from .frequency import validate_sampled_grid
from .problem import SampledProblem
from .weights import DeltaWeight

__all__ = ["SampledDesign", "sampled_design_to_dict", "sampled_design_from_dict", "FORMAT"]

#: The ``format`` tag of serialised sampled designs.
FORMAT = "qconvex.sampled_design"
#: Version of that format.
FORMAT_VERSION = 1


@dataclass(frozen=True, repr=False)
class SampledDesign(Design):
    """A designed sampled Q-filter with its verified performance on the unit circle.

    Attributes
    ----------
    delta_filter : DeltaFilter
        The filter in the delta operator (the designed coefficients).

    Notes
    -----
    The other attributes are those of :class:`qconvex.Design`; ``q_filter`` has
    ``dt = Ts`` and ``evaluation`` is a :class:`~qconvex.sampled.SampledEvaluation`.
    """

    delta_filter: DeltaFilter

    def __post_init__(self) -> None:
        if not isinstance(self.delta_filter, DeltaFilter):
            raise TypeError(f"delta_filter must be a DeltaFilter, got {type(self.delta_filter).__name__}")

    @property
    def is_discrete(self) -> bool:
        """True: Q is a discrete-time filter."""
        return True

    @property
    def sampling_time(self) -> float:
        """Ts in seconds (``q_filter.dt``)."""
        return self.delta_filter.sampling_time

    @property
    def coefficients(self) -> DeltaFilter:  # type: ignore[override]
        """The delta-domain filter: ascending b_i, a_i in delta = (z - 1) / Ts."""
        return self.delta_filter

    @property
    def sensitivity(self) -> control.TransferFunction:
        """1 - Q(z) with ``dt = Ts``, from the exact N - M in delta."""
        return self.delta_filter.sensitivity_transfer_function()

    def summary(self) -> str:
        """The table of :meth:`qconvex.Design.summary` with the sampling time."""
        rows = super().summary().splitlines()
        name_width = len(rows[0]) - len(self.method) - 2   # rows are "name<pad>  value"
        ts = self.sampling_time
        extra = f"{'time domain':<{name_width}}  discrete, Ts = {ts:.6g} s (Nyquist {math.pi / ts:.6g} rad/s)"
        return "\n".join(rows[:2] + [extra] + rows[2:])

    def __repr__(self) -> str:
        return (f"SampledDesign(method={self.method!r}, structure={self.structure}, "
                f"gamma={self.gamma:.6g}, Ts={self.sampling_time:.6g}, "
                f"status={self.statistics.status.value!r})")

    def to_dict(self) -> dict:
        """A JSON-ready dict (see :func:`sampled_design_to_dict`)."""
        return sampled_design_to_dict(self)

    def to_json(self, path: str | None = None) -> str:
        """The design as JSON text; also written to ``path`` when given.

        Parameters
        ----------
        path : str, optional
            File to write.
        """
        return json_text(sampled_design_to_dict(self), path)

    @classmethod
    def from_dict(cls, data: dict) -> "SampledDesign":
        """Rebuild a SampledDesign from :meth:`to_dict` output (bit-exact coefficients).

        Parameters
        ----------
        data : dict
            The dict written by :func:`sampled_design_to_dict`.
        """
        return sampled_design_from_dict(data)

    def plot(self, ax: Any = None, frequencies: Any = None):
        """Bode magnitude of |Q| and |1 - Q| on the unit circle against their bounds.

        Parameters
        ----------
        ax : pair of matplotlib Axes, optional
            Axes for |Q| and |1 - Q|.
        frequencies : array_like, optional
            Frequencies in rad/s, at most pi / Ts (default: the problem's grid).
        """
        if frequencies is None:
            omega = self.problem.frequency_grid(800)
        else:
            omega = validate_sampled_grid(frequencies, self.sampling_time, "frequencies")
        return plot_designs([self], ax=ax, frequencies=omega)


def _weight_to_dict(system: Any) -> dict:
    if isinstance(system, DeltaWeight):
        return {"type": "delta_weight", "zeros": to_jsonable(system.zeros), "poles": to_jsonable(system.poles),
                "gain": to_jsonable(system.gain), "integrators": system.integrators,
                "nyquist_zeros": system.nyquist_zeros, "sampling_time": to_jsonable(system.sampling_time),
                "system": _weight_to_dict(system.system)}
    data = weight_to_dict(system)
    if not isinstance(system, control.FrequencyResponseData) and system.isdtime(strict=True):
        data["dt"] = float(system.dt)
    return data


def _weight_from_dict(data: dict) -> Any:
    if data["type"] == "delta_weight":
        values = from_jsonable({k: v for k, v in data.items() if k != "system"})
        return DeltaWeight(np.array(values["zeros"], dtype=complex), np.array(values["poles"], dtype=complex),
                           float(values["gain"]), int(values["integrators"]), int(values["nyquist_zeros"]),
                           float(values["sampling_time"]), _weight_from_dict(data["system"]))
    weight = weight_from_dict({k: v for k, v in data.items() if k != "dt"})
    if "dt" in data:
        transfer = control.tf(weight)
        weight = control.tf(transfer.num[0][0], transfer.den[0][0], float(data["dt"]))
    return weight


def sampled_design_to_dict(design: SampledDesign) -> dict:
    """A JSON-ready dict of a sampled design, its problem and its evaluation.

    Parameters
    ----------
    design : SampledDesign
        The design.

    Returns
    -------
    dict
        Format ``"qconvex.sampled_design"``: the delta coefficients (ascending,
        shortest round-trip floats, so a_i = b_i survives), the z-coefficients
        (descending, as python-control stores them), Ts, the weights (discrete ones
        with their ``dt``), the grid of a grid-only problem, and the evaluation.
    """
    transfer = design.q_filter
    problem = design.problem
    return {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "sampling_time": to_jsonable(design.sampling_time),
        "method": design.method,
        "structure": to_jsonable(design.structure),
        **({} if design.requested_structure is None else
           {"requested_structure": to_jsonable(design.requested_structure)}),
        "delta_filter": {
            "numerator": to_jsonable(design.delta_filter.numerator),
            "denominator": to_jsonable(design.delta_filter.denominator),
            "order": "ascending powers of delta = (z - 1) / Ts",
        },
        "q_filter": {
            "numerator": to_jsonable(np.asarray(transfer.num[0][0], dtype=float)),
            "denominator": to_jsonable(np.asarray(transfer.den[0][0], dtype=float)),
            "order": "descending powers of z",
        },
        "gamma": to_jsonable(design.gamma),
        "claimed_gamma": to_jsonable(design.claimed_gamma),
        "bracket": to_jsonable(design.bracket),
        "statistics": to_jsonable(design.statistics),
        "evaluation": to_jsonable(design.evaluation),
        "details": {"type": type(design.details).__name__, **to_jsonable(design.details)},
        "problem": {
            "performance_weight": _weight_to_dict(problem.performance_weight),
            "robustness_weight": _weight_to_dict(problem.robustness_weight),
            "grid": to_jsonable(problem.data_frequencies()) if problem.is_frequency_data else None,
        },
    }


def sampled_design_from_dict(data: dict) -> SampledDesign:
    """Rebuild a :class:`SampledDesign` from :func:`sampled_design_to_dict` output.

    Parameters
    ----------
    data : dict
        The dict (or its parsed JSON).

    Returns
    -------
    SampledDesign
        Bit-identical delta coefficients; evaluation, statistics and details as stored.

    Raises
    ------
    ValueError
        If the dict is not a sampled design of a known format version.
    """
    if data.get("format") != FORMAT or data.get("version") != FORMAT_VERSION:
        raise ValueError(
            f"not a qconvex sampled design (format={data.get('format')!r}, "
            f"version={data.get('version')!r}); expected format {FORMAT!r} version {FORMAT_VERSION}"
        )
    ts = float(data["sampling_time"])
    stored = data["problem"]
    grid = stored.get("grid")
    problem = SampledProblem(
        _weight_from_dict(stored["performance_weight"]), _weight_from_dict(stored["robustness_weight"]),
        ts, grid=None if grid is None else tuple(from_jsonable(grid)),
    )
    delta = from_jsonable(data["delta_filter"])
    delta_filter = DeltaFilter(FilterCoefficients(np.array(delta["numerator"]), np.array(delta["denominator"])), ts)
    statistics = from_jsonable(data["statistics"])
    statistics["status"] = Status(statistics["status"])
    details = details_from_dict(data["details"])
    return SampledDesign(
        method=data["method"], structure=Structure(**data["structure"]),
        q_filter=delta_filter.to_transfer_function(),
        evaluation=SampledEvaluation(**from_jsonable(data["evaluation"])),
        statistics=SolverStatistics(**statistics), bracket=GammaBracket(**from_jsonable(data["bracket"])),
        claimed_gamma=from_jsonable(data["claimed_gamma"]), details=details, problem=problem,
        delta_filter=delta_filter,
        requested_structure=(Structure(**data["requested_structure"])
                             if data.get("requested_structure") else None),
    )
