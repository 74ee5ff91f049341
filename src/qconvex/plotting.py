"""Bode-magnitude figures of designs against the bounds of (29).

(29) reads, frequency by frequency, |Q| < 1 / |W_TD| and |1 - Q| < 1 / (gamma |W_C|)
(jointly, as a 2-norm).  The figure shows |Q| and |1 - Q| of each design with those
bounds dashed.  Figures are built on :class:`matplotlib.figure.Figure` directly (no
pyplot state), so plotting is safe in scripts, tests and worker processes.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["plot_designs", "default_frequencies"]


def default_frequencies(designs: Sequence[Any], points: int = 800) -> np.ndarray:
    """A log grid covering the problem's characteristic frequencies and the filters' poles."""
    problem = designs[0].problem
    data = problem.data_frequencies()
    if data is not None:
        return data
    low, high = problem.frequency_band(decades=1.0)
    for item in designs:
        poles = np.abs(item.coefficients.poles())
        low, high = min(low, poles.min() / 100), max(high, poles.max() * 100)
    return np.logspace(np.log10(low), np.log10(high), points)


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
        Axes for |Q| and |1 - Q|; a new two-panel figure is made when omitted.
    frequencies : array_like, optional
        Frequencies in rad/s; default :func:`default_frequencies`.
    units : {"rad/s", "Hz"}
        Units of the frequency axis.
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    if not designs:
        raise ValueError("plot_designs needs at least one design")
    if units not in ("rad/s", "Hz"):
        raise ValueError(f"units must be 'rad/s' or 'Hz', got {units!r}")
    omega = default_frequencies(designs) if frequencies is None else np.asarray(frequencies, dtype=float)
    axis = omega / (2 * np.pi) if units == "Hz" else omega
    if ax is None:
        figure = Figure(figsize=(8.0, 6.5), layout="constrained")
        top, bottom = figure.subplots(2, 1, sharex=True)
    else:
        top, bottom = ax
        figure = top.figure
    problem = designs[0].problem
    robust = np.abs(problem.robustness.response(omega))
    weight = np.abs(problem.performance.response(omega))
    with np.errstate(divide="ignore"):
        top.semilogx(axis, -20 * np.log10(robust), "k--", linewidth=1.2, label="1/|W_TD| (bound on |Q|)")
    for index, item in enumerate(designs):
        color = f"C{index}"
        label = f"{item.method} {item.structure}: gamma={item.gamma:.4g}"
        coefficients = item.coefficients
        top.semilogx(axis, 20 * np.log10(np.abs(coefficients.response(omega))), color=color, label=label)
        sensitivity = np.abs(coefficients.sensitivity_response(omega))
        bottom.semilogx(axis, 20 * np.log10(sensitivity), color=color, label=f"|1-Q| {item.method}")
        with np.errstate(divide="ignore"):
            bottom.semilogx(axis, -20 * np.log10(item.gamma * weight), "--", color=color,
                            linewidth=1.0, label=f"1/(gamma |W_C|) {item.method}")
    top.set_ylabel("|Q| [dB]")
    bottom.set_ylabel("|1 - Q| [dB]")
    bottom.set_xlabel(f"frequency [{units}]")
    for panel in (top, bottom):
        panel.grid(True, which="both", alpha=0.3)
        panel.legend(fontsize=7, loc="best")
    top.set_ylim(bottom=max(top.get_ylim()[0], -80))
    bottom.set_ylim(bottom=max(bottom.get_ylim()[0], -120), top=20)
    if title:
        figure.suptitle(title)
    return figure
