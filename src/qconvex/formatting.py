"""Frequencies in text: the one formatter of every summary table and message.

A frequency is printed in rad/s with six significant digits; the limit w -> infinity
(a norm attained at infinite frequency, a peak of a biproper row) as "infinity";
an unknown frequency (no peak, an unstable filter) as "-".

Examples
--------
>>> frequency_text(1234.5678), frequency_text(float("inf")), frequency_text(None)
('1234.57 rad/s', 'infinity', '-')
>>> "||W_TD Q||_inf = 0.5" + at_frequency(10.0)
'||W_TD Q||_inf = 0.5 at 10 rad/s'
"""

from __future__ import annotations

import math

__all__ = ["frequency_text", "at_frequency"]


def frequency_text(value: float | None) -> str:
    """A frequency in rad/s as text: "12.5 rad/s", "infinity" or "-" (unknown).

    Parameters
    ----------
    value : float or None
        rad/s; ``inf`` for the limit at infinite frequency, None when unknown.

    See Also
    --------
    at_frequency : the same with " at " in front, and nothing when unknown.
    """
    if value is None:
        return "-"
    return "infinity" if math.isinf(value) else f"{value:.6g} rad/s"


def at_frequency(value: float | None) -> str:
    """" at 12.5 rad/s", " at infinity", or "" when the frequency is unknown.

    Parameters
    ----------
    value : float or None
        rad/s, as for :func:`frequency_text`.

    See Also
    --------
    frequency_text : the frequency alone.
    """
    return "" if value is None else f" at {frequency_text(value)}"
