"""Bode-magnitude figures of designs against the bounds of (29), ready for a paper.

(29) reads, frequency by frequency, |Q| < 1 / |W_TD| and |1 - Q| < 1 / (gamma |W_C|)
(jointly, as a 2-norm).  The figure shows |Q| and |1 - Q| of each design with those
bounds dashed.  What makes it fit for a paper:

* the frequency range is fitted to what matters: the weights' corner and 0 dB
  frequencies and the filters' -3 dB bandwidths, with half a decade of margin
  (:func:`fitted_band`), not to the fastest pole of a filter;
* the legend sits outside the axes (right of a single figure, below each column of
  a grid), with one entry per design (method, structure Omega(n, k, q) of the
  returned filter, verified gamma) and one per line style, not one per curve;
* the bounds are drawn on top of the designs, so that coinciding curves cannot
  hide them, and every axis has its unit.

Figures are built on :class:`matplotlib.figure.Figure` directly (no pyplot state),
so plotting is safe in scripts, tests and worker processes.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["plot_designs", "plot_design_grid", "default_frequencies", "fitted_band",
           "transient_window", "design_label", "BAND_MARGIN_DECADES"]

#: Decades of margin beyond the lowest and the highest frequency that matters.
BAND_MARGIN_DECADES = 0.5
#: Points of the default frequency grid.
DEFAULT_POINTS = 800
#: Lowest magnitude shown (dB) in the |Q| and |1 - Q| panels.
Q_FLOOR_DB, SENSITIVITY_FLOOR_DB = -80.0, -120.0
#: Highest magnitude shown (dB).
CEILING_DB = 20.0
#: z-order of the bounds (above every design curve).
BOUND_ZORDER = 5
#: A transient has settled when it stays within this fraction of its peak.
SETTLING_FRACTION = 0.05
#: The time window is this multiple of the latest settling time.
WINDOW_MARGIN = 1.5


def _filter_of(item: Any) -> Any:
    return item.coefficients


def fitted_band(problem: Any, designs: Sequence[Any] = (),
                margin: float = BAND_MARGIN_DECADES) -> tuple[float, float]:
    """The frequency band (rad/s) of a figure: the weights' characteristic
    frequencies and the designs' -3 dB bandwidths, with ``margin`` decades each side.

    Parameters
    ----------
    problem : InnerLoopProblem or similar
        Has ``characteristic_frequencies()``.
    designs : sequence of Design, optional
        Their filters' bandwidths widen the band.
    margin : float, optional
        Decades beyond the lowest and the highest of those frequencies.

    Examples
    --------
    >>> from qconvex import InnerLoopProblem, integral_weight, makeweight
    >>> problem = InnerLoopProblem(integral_weight(0, 10.0), makeweight(0.01, 100.0, 4.0))
    >>> problem.characteristic_frequencies().round(2).tolist()
    [0.97, 10.0, 100.0, 387.32]
    >>> [round(f, 2) for f in fitted_band(problem)]   # half a decade beyond them
    [0.31, 1224.81]
    """
    values = [float(v) for v in np.asarray(problem.characteristic_frequencies(), dtype=float)]
    for item in designs:
        try:
            bandwidth = float(_filter_of(item).bandwidth())
        except (AttributeError, ValueError):
            continue
        if math.isfinite(bandwidth) and bandwidth > 0:
            values.append(bandwidth)
    values = [v for v in values if math.isfinite(v) and v > 0]
    if not values:
        return 10.0 ** (-1 - margin), 10.0 ** (1 + margin)
    return min(values) * 10.0 ** (-margin), max(values) * 10.0**margin


def default_frequencies(designs: Sequence[Any], points: int = DEFAULT_POINTS) -> np.ndarray:
    """A log grid over :func:`fitted_band` (the data frequencies for data weights).

    For a sampled problem the grid ends at the Nyquist frequency pi / Ts.
    """
    problem = designs[0].problem
    data = problem.data_frequencies()
    if data is not None:
        return data
    low, high = fitted_band(problem, designs)
    sampling_time = getattr(problem, "sampling_time", None)
    if sampling_time:   # a sampled response repeats beyond the Nyquist frequency
        high = min(high, math.pi / float(sampling_time))
        low = min(low, 1e-3 * high)
    return np.logspace(np.log10(low), np.log10(high), points)


def design_label(item: Any) -> str:
    """"method Omega(n, k, q) gamma = ..." with the structure of the returned filter."""
    structure = item.structure
    text = (f"{item.method} Ω({structure.order}, {structure.relative_degree}, "
            f"{structure.internal_model_order})")
    requested = getattr(item, "requested_structure", None)
    if requested is not None:
        text += f" [full order; n = {requested.order} asked]"
    return f"{text}, γ = {item.gamma:.4g}"


def transient_window(times: ArrayLike, responses: Sequence[ArrayLike],
                     fraction: float = SETTLING_FRACTION, margin: float = WINDOW_MARGIN) -> float:
    """The end of a time window fitted to transients: ``margin`` x the median over the
    responses of their settling time (the last time a response is outside
    ``fraction`` of its peak deviation from its final value), at least every peak.

    The median, not the latest, so that one slow design (a low-order classical filter
    creeping back) does not squeeze the others' transients into a corner; its tail
    continues beyond the window.

    Examples
    --------
    >>> t = np.linspace(0.0, 10.0, 1001)
    >>> round(transient_window(t, [np.exp(-t) * np.sin(5 * t)]), 1) < 10.0
    True
    """
    t = np.asarray(times, dtype=float)
    settled, peaks = [], []
    for values in responses:
        y = np.asarray(values, dtype=float)
        deviation = np.abs(y - y[-1])
        peak = deviation.max()
        if peak <= 0.0:
            continue
        outside = np.nonzero(deviation > fraction * peak)[0]
        settled.append(float(t[min(outside[-1] + 1, t.size - 1)]) if outside.size else 0.0)
        peaks.append(float(t[int(np.argmax(np.abs(y)))]))
    if not settled or max(settled) <= 0.0:
        return float(t[-1])
    window = max(margin * float(np.median(settled)), WINDOW_MARGIN * max(peaks))
    return float(min(t[-1], window))


def _db(values: ArrayLike) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(np.abs(np.asarray(values)), 1e-300))


def _style_handles(kinds: Sequence[str]) -> list:
    from matplotlib.lines import Line2D

    styles = {
        "design": Line2D([], [], color="0.35", lw=1.4, label="solid: |Q| (top), |1 - Q| (bottom)"),
        "own bound": Line2D([], [], color="0.35", lw=1.0, ls="--",
                            label="dashed, same colour: 1/(γ |W_C|) at that design's γ"),
        "robustness": Line2D([], [], color="k", lw=1.6, ls="--", label="black dashed: 1/|W_TD| (bound on |Q|)"),
    }
    return [styles[kind] for kind in kinds]


def _draw(designs: Sequence[Any], top: Any, bottom: Any, omega: np.ndarray, units: str,
          colors: Sequence[Any] | None = None) -> list:
    """Draw designs and bounds on two axes; return the designs' legend handles."""
    axis = omega / (2 * np.pi) if units == "Hz" else omega
    problem = designs[0].problem
    robust = np.abs(problem.robustness.response(omega))
    weight = np.abs(problem.performance.response(omega))
    handles = []
    for index, item in enumerate(designs):
        color = colors[index] if colors is not None else f"C{index}"
        coefficients = item.coefficients
        (line,) = top.semilogx(axis, _db(coefficients.response(omega)), color=color, lw=1.3,
                               label=design_label(item))
        bottom.semilogx(axis, _db(coefficients.sensitivity_response(omega)), color=color, lw=1.3)
        bottom.semilogx(axis, -_db(item.gamma * weight), "--", color=color, lw=1.0)
        handles.append(line)
    top.semilogx(axis, -_db(robust), "k--", lw=1.6, zorder=BOUND_ZORDER)
    top.set_ylabel("|Q(jω)| [dB]")
    bottom.set_ylabel("|1 − Q(jω)| [dB]")
    bottom.set_xlabel(f"frequency ω [{units}]" if units == "rad/s" else f"frequency f [{units}]")
    for panel in (top, bottom):
        panel.grid(True, which="both", alpha=0.3)
        panel.set_xlim(axis[0], axis[-1])
    top.set_ylim(max(top.get_ylim()[0], Q_FLOOR_DB), CEILING_DB)
    bottom.set_ylim(max(bottom.get_ylim()[0], SENSITIVITY_FLOOR_DB), CEILING_DB)
    return handles


def _check_units(units: str) -> None:
    from .errors import InvalidOptionError

    if units not in ("rad/s", "Hz"):
        raise InvalidOptionError(f"units must be 'rad/s' or 'Hz', got {units!r}")


def plot_designs(
    designs: Sequence[Any],
    ax: Any = None,
    frequencies: ArrayLike | None = None,
    units: str = "rad/s",
    title: str | None = None,
):
    """Plot |Q| and |1 - Q| of designs of one problem, with the (29) bounds dashed.

    Parameters
    ----------
    designs : sequence of Design
        Designs of the same problem.
    ax : pair of matplotlib Axes, optional
        Axes for |Q| and |1 - Q|; a new two-panel figure (legend on its right) is
        made when omitted.  With given axes the legend goes below the lower one.
    frequencies : array_like, optional
        Frequencies in rad/s; default :func:`default_frequencies` (fitted to the
        weights' corners and the filters' bandwidths).
    units : {"rad/s", "Hz"}
        Units of the frequency axis.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    InvalidOptionError
        For no designs or unknown units (a ``ValueError``).
    """
    from matplotlib.figure import Figure

    from .errors import InvalidOptionError

    if not designs:
        raise InvalidOptionError("plot_designs needs at least one design; got none")
    _check_units(units)
    omega = default_frequencies(designs) if frequencies is None else np.asarray(frequencies, dtype=float)
    if ax is None:
        figure = Figure(figsize=(10.0, 6.5), layout="constrained")
        top, bottom = figure.subplots(2, 1, sharex=True)
    else:
        top, bottom = ax
        figure = top.figure
    handles = _draw(designs, top, bottom, omega, units)
    handles += _style_handles(("design", "own bound", "robustness"))
    if ax is None:
        figure.legend(handles=handles, loc="outside right upper", fontsize=8, frameon=False)
    else:
        bottom.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=7,
                      frameon=False, ncol=1)
    if title:
        figure.suptitle(title)
    return figure


def plot_design_grid(groups: Sequence[tuple[str, Sequence[Any]]], title: str | None = None,
                     units: str = "rad/s"):
    """A grid of |Q| / |1 - Q| panels, one column per group (e.g. per q), with the
    methods in the same colour in every column and one legend below each column.

    Parameters
    ----------
    groups : sequence of (title, designs)
        Each column's title and its designs (of one problem).
    title : str, optional
        Figure title.
    units : {"rad/s", "Hz"}
        Units of the frequency axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    from .errors import InvalidOptionError

    groups = [(name, list(items)) for name, items in groups if items]
    if not groups:
        raise InvalidOptionError("plot_design_grid needs at least one group with designs; got none")
    _check_units(units)
    methods: list[str] = []
    for _, items in groups:
        for item in items:
            if item.method not in methods:
                methods.append(item.method)
    palette = {method: f"C{index}" for index, method in enumerate(methods)}
    figure = Figure(figsize=(5.2 * len(groups), 9.0), layout="constrained")
    axes = figure.subplots(2, len(groups), squeeze=False)
    for column, (name, items) in enumerate(groups):
        top, bottom = axes[0, column], axes[1, column]
        top.sharex(bottom)
        omega = default_frequencies(items)
        handles = _draw(items, top, bottom, omega, units, colors=[palette[i.method] for i in items])
        top.set_title(name)
        if column == 0:
            handles += _style_handles(("design", "own bound", "robustness"))
        bottom.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=7,
                      frameon=False, ncol=1)
    if title:
        figure.suptitle(title)
    return figure
