"""Building blocks of the cases' weights and outer controllers.

The built-in cases are data: their weights are products of the few shapes below,
with numbers chosen once by the documented scans of each case module and checked
by the test suite (coverage (15), precondition of section 2.3, (23), (27)).

* :func:`band_rise` - k ((s/z + 1) / (s/p + 1))^r: flat k below z, rising like
  w^r between z and p, flat k (p/z)^r above p (the shape of W_T and W_TD of the
  hard-disk-drive cases);
* :func:`high_pass` - s / (s + w0): the low-frequency roll-off of W_TD (E(w) of
  (23) grows without bound as |L| does, so W_TD may vanish at DC);
* :func:`resonance_bump` - (s^2 + 2 zn w s + w^2) / (s^2 + 2 zd w s + w^2): 1 at DC
  and at infinity, peak zn / zd at w (covers a lightly damped mode whose frequency
  and damping vary);
* :func:`lead` and :func:`pi_lead` - loop-shaping outer controllers with the gain
  set so that |Pn C| = 1 at the chosen crossover.
"""

from __future__ import annotations

import control
import numpy as np

__all__ = ["band_rise", "high_pass", "resonance_bump", "lead", "pi_lead"]


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return value


def band_rise(gain: float, zero: float, pole: float, power: int) -> control.TransferFunction:
    """k ((s/z + 1) / (s/p + 1))^r, a weight rising by (p/z)^r between z and p.

    Parameters
    ----------
    gain : float
        k = |W(0)| > 0.
    zero, pole : float
        z < p in rad/s.
    power : int
        r >= 1.

    Raises
    ------
    ValueError
        If a number is not positive and finite, z >= p, or r < 1.

    Examples
    --------
    >>> W = band_rise(0.1, 10.0, 1000.0, 2)
    >>> round(float(abs(W(1e9j))), 6)
    1000.0
    """
    gain, zero, pole = _positive("gain", gain), _positive("zero", zero), _positive("pole", pole)
    if not zero < pole:
        raise ValueError(f"band_rise needs zero < pole, got zero={zero!r}, pole={pole!r}")
    if isinstance(power, bool) or not isinstance(power, (int, np.integer)) or power < 1:
        raise ValueError(f"power must be an integer >= 1, got {power!r}")
    factor = control.tf([1.0 / zero, 1.0], [1.0 / pole, 1.0])
    weight = control.tf([gain], [1.0])
    for _ in range(power):
        weight = weight * factor
    return weight


def high_pass(corner: float) -> control.TransferFunction:
    """s / (s + w0): 0 at DC, 1 at infinity, 1/sqrt(2) at w0.

    Parameters
    ----------
    corner : float
        w0 in rad/s.

    Raises
    ------
    ValueError
        If w0 is not positive and finite.

    Examples
    --------
    >>> round(float(abs(high_pass(10.0)(10j))) ** 2, 12)
    0.5
    """
    return control.tf([1.0, 0.0], [1.0, _positive("corner", corner)])


def resonance_bump(frequency: float, numerator_damping: float, denominator_damping: float) -> control.TransferFunction:
    """(s^2 + 2 zn w s + w^2) / (s^2 + 2 zd w s + w^2): 1 at 0 and inf, zn/zd at w.

    Parameters
    ----------
    frequency : float
        w in rad/s.
    numerator_damping, denominator_damping : float
        zn > zd > 0.

    Raises
    ------
    ValueError
        If a number is not positive and finite or zn <= zd.

    Notes
    -----
    At w (1 + d), |bump| ~ sqrt(d^2 + zn^2) / sqrt(d^2 + zd^2) for small d, so a
    bump centred on a band of half-width d covers a peak ratio of at least that
    value across the band.

    Examples
    --------
    >>> B = resonance_bump(100.0, 0.2, 0.02)
    >>> round(float(abs(B(100j))), 9)
    10.0
    """
    w = _positive("frequency", frequency)
    zn = _positive("numerator_damping", numerator_damping)
    zd = _positive("denominator_damping", denominator_damping)
    if not zn > zd:
        raise ValueError(
            f"a bump needs numerator_damping > denominator_damping, got {zn!r} <= {zd!r}"
        )
    return control.tf([1.0, 2.0 * zn * w, w * w], [1.0, 2.0 * zd * w, w * w])


def lead(plant: control.TransferFunction, crossover: float, ratio: float) -> control.TransferFunction:
    """Lead compensator k (s/wz + 1)/(s/wp + 1), wz = wc/sqrt(a), wp = wc sqrt(a), |P C(j wc)| = 1.

    Parameters
    ----------
    plant : control.TransferFunction
        The nominal plant Pn.
    crossover : float
        wc in rad/s.
    ratio : float
        a = wp / wz >= 1 (a = 1 gives a pure gain); the phase lead at wc is
        asin((a - 1)/(a + 1)).

    Raises
    ------
    ValueError
        If wc is not positive and finite or a < 1.

    Examples
    --------
    >>> import control
    >>> P = control.tf([1.0], [1.0, 0.0, 0.0])
    >>> C = lead(P, 10.0, 4.0)
    >>> round(float(abs(P(10j) * C(10j))), 12)
    1.0
    """
    wc = _positive("crossover", crossover)
    if not (np.isfinite(ratio) and ratio >= 1.0):
        raise ValueError(f"ratio must be finite and >= 1, got {ratio!r}")
    root = np.sqrt(ratio)
    shape = control.tf([root / wc, 1.0], [1.0 / (wc * root), 1.0])
    gain = 1.0 / abs(plant(1j * wc) * shape(1j * wc))
    return gain * shape


def pi_lead(plant: control.TransferFunction, crossover: float, ratio: float,
            integral_ratio: float) -> control.TransferFunction:
    """PI-lead k (s + wi)/s (s/wz + 1)/(s/wp + 1) with wi = wc / integral_ratio, |P C(j wc)| = 1.

    Parameters
    ----------
    plant : control.TransferFunction
        The nominal plant Pn.
    crossover : float
        wc in rad/s.
    ratio : float
        a = wp / wz >= 1 of the lead part.
    integral_ratio : float
        wc / wi > 0: the integral corner sits this factor below the crossover.

    Raises
    ------
    ValueError
        If a number is out of range.

    Examples
    --------
    >>> import control
    >>> P = control.tf([1.0], [1.0, 1.0, 1.0])
    >>> C = pi_lead(P, 10.0, 4.0, 8.0)
    >>> round(float(abs(P(10j) * C(10j))), 12)
    1.0
    """
    wc = _positive("crossover", crossover)
    wi = wc / _positive("integral_ratio", integral_ratio)
    if not (np.isfinite(ratio) and ratio >= 1.0):
        raise ValueError(f"ratio must be finite and >= 1, got {ratio!r}")
    root = np.sqrt(ratio)
    shape = control.tf([root / wc, 1.0], [1.0 / (wc * root), 1.0]) * control.tf([1.0, wi], [1.0, 0.0])
    gain = 1.0 / abs(plant(1j * wc) * shape(1j * wc))
    return gain * shape
