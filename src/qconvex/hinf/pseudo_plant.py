"""The pseudo plant P~ of equations (3)-(5).

The paper turns the Q-filter problem (1) into a standard H-infinity problem by a
pseudo loop L~ = Q (1 - Q)^-1 (3) factored as L~ = P~ K~ (5), with P~ an arbitrary
stable transfer function; Q = P~ K~ (1 + P~ K~)^-1 (4).  Because P~ is stable, every
stabilising K~ is K~ = Y (1 - P~ Y)^-1 with Y stable (Youla), so

    Q = P~ Y,    Y in RH-infinity,

and with a minimum-phase P~ without finite zeros the Q reached are exactly the
stable Q whose relative degree is at least rel(P~): Q = P~ Y is stable and rolls off
at least like P~, and conversely Y = Q / P~ is stable and proper for such a Q.

Relative degree actually reached
--------------------------------
The central H-infinity controller is strictly proper whenever D12' D11 = 0 (measured:
SLICOT's SB10FD returns D_K = 0 exactly, and the formula of
:mod:`qconvex.hinf.riccati` gives D_Y = -(D12' D12)^-1 D12' D11).  With the paper's
choice rel(P~) = k the central Q therefore has relative degree k + 1, outside
Omega(n, k, q).  The default pseudo plant has relative degree k - 1 and the central
controller supplies the last one; where that is impossible (W_TD improper by k, or
k = 1 with a biproper W_C) the pseudo plant has relative degree k and a
non-central controller with a nonzero feedthrough is used
(:func:`pseudo_plant_relative_degree`).

Default: P~(s) = 1 / (s / p + 1)^(k - 1), with p the problem's frequency scale (the
geometric mean of the weights' characteristic frequencies); for k = 1 it is P~ = 1.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1, equations (3)-(5).
.. [2] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996, the Youla parametrisation of the stabilising controllers of a stable plant.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InvalidStructureError, InvalidWeightError
from ..realization import Realization, zpk_cascade
from ..weights import RationalWeight, validate_weight

__all__ = [
    "PseudoPlant",
    "default_pseudo_plant",
    "validate_pseudo_plant",
    "pseudo_plant_relative_degree",
    "inverse_magnitude",
    "all_pass_pseudo_plant",
]


@dataclass(frozen=True)
class PseudoPlant:
    """A stable pseudo plant P~ = gain prod(s - z) / prod(s - p).

    Minimum phase when it comes from :func:`default_pseudo_plant` or
    :func:`validate_pseudo_plant`; :func:`all_pass_pseudo_plant` builds one whose
    zeros in the right half plane are structural (Q = P~ Y has them exactly).

    Attributes
    ----------
    zeros, poles : ndarray of complex
        Finite zeros and poles (rad/s), all in the open left half plane.
    gain : float
        Leading-coefficient ratio.
    system : control.TransferFunction
        P~ as a python-control object.
    pole : float or None
        The repeated pole p of the default P~ = 1/(s/p + 1)^k (None for a user P~).
    label : str
        The description of a pseudo plant built for a purpose ("" otherwise: see
        :meth:`describe`).
    """

    zeros: NDArray[np.complex128]
    poles: NDArray[np.complex128]
    gain: float
    system: control.TransferFunction = field(repr=False)
    pole: float | None = None
    label: str = ""

    @property
    def relative_degree(self) -> int:
        """rel(P~) = number of poles - number of zeros."""
        return int(self.poles.size - self.zeros.size)

    @property
    def dc_gain(self) -> float:
        """P~(0)."""
        value = self.gain * np.prod(-self.zeros) / np.prod(-self.poles)
        return float(np.real(value))

    def realization(self, frequency_scale: float) -> Realization:
        """Cascade realisation of P~(w0 s') in the scaled variable s' = s / w0."""
        w0 = float(frequency_scale)
        gain = self.gain * w0 ** (self.zeros.size - self.poles.size)
        return zpk_cascade(self.zeros / w0, self.poles / w0, gain)

    def describe(self) -> str:
        """A one-line description for the design summary."""
        if self.label:
            return self.label
        if self.pole is not None:
            if self.relative_degree == 0:
                return "P~ = 1"
            return f"P~ = 1/(s/{self.pole:.4g} + 1)^{self.relative_degree}"
        return (f"user P~ ({self.poles.size} poles, {self.zeros.size} zeros, "
                f"relative degree {self.relative_degree})")


def default_pseudo_plant(relative_degree: int, pole: float) -> PseudoPlant:
    """P~(s) = 1 / (s / p + 1)^kp, the default of (5) (P~ = 1 for kp = 0).

    Parameters
    ----------
    relative_degree : int
        kp >= 0.
    pole : float
        p > 0 in rad/s.

    Raises
    ------
    ValueError
        If kp < 0 or p is not finite and positive.

    Examples
    --------
    >>> default_pseudo_plant(2, 10.0).describe()
    'P~ = 1/(s/10 + 1)^2'
    """
    if isinstance(relative_degree, bool) or not isinstance(relative_degree, (int, np.integer)) \
            or relative_degree < 0:
        raise ValueError(f"pseudo-plant relative degree must be an integer >= 0, got {relative_degree!r}")
    if not (np.isfinite(pole) and pole > 0):
        raise ValueError(f"pseudo_plant_pole must be finite and > 0 rad/s, got {pole!r}")
    p = float(pole)
    poles = np.full(int(relative_degree), -p, dtype=complex)
    system = control.tf([1.0], [1.0])
    factor = control.tf([1.0], [1.0 / p, 1.0])
    for _ in range(int(relative_degree)):
        system = system * factor
    return PseudoPlant(np.zeros(0, dtype=complex), poles, float(p ** relative_degree), system, p)


def all_pass_pseudo_plant(count: int, zero: float, roll_off: int = 0,
                          roll_off_pole: float | None = None) -> PseudoPlant:
    """P~(s) = ((c - s) / (c + s))^count / (s/p + 1)^r: stable, count zeros at s = c > 0.

    With r = 0 (all-pass) Q = P~ Y, Y stable and proper, ranges over exactly the
    stable proper Q that vanish ``count`` times at s = c: such a Q gives
    Y = Q (c + s)^count / (c - s)^count, stable (the zeros cancel the factor
    (c - s)^-count) and proper (P~ is biproper); conversely P~ Y has the zeros.  Its
    relative degree is 0, so the structure's relative degree is carried by the zeros,
    not by the roll-off (the bilinear image of a sampled problem: the k samples of
    delay of Q(z) are k zeros of Q(w) at w = 2 / Ts, :mod:`qconvex.sampled.hinf`).
    With r > 0 the Q reached are those that also vanish r times at s = infinity
    (Y = Q / P~ must stay proper): the roll-off part keeps W_TD P~ small far above
    the band, as the default pseudo plant 1/(s/p + 1)^kp of continuous time does.

    Parameters
    ----------
    count : int
        Number of zeros, >= 1.
    zero : float
        c > 0 (rad/s).
    roll_off : int, optional
        r >= 0, the relative degree of the minimum-phase factor.
    roll_off_pole : float, optional
        p > 0 (rad/s); required when r > 0.

    Returns
    -------
    PseudoPlant

    Raises
    ------
    ValueError
        If count < 1 or c is not finite and positive.

    References
    ----------
    .. [1] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
       Hall, 1996, the Youla parametrisation of the stabilising controllers of a
       stable plant.

    Examples
    --------
    >>> plant = all_pass_pseudo_plant(2, 100.0)
    >>> plant.relative_degree, plant.zeros.real.tolist(), plant.dc_gain
    (0, [100.0, 100.0], 1.0)
    >>> all_pass_pseudo_plant(1, 100.0, roll_off=1, roll_off_pole=10.0).relative_degree
    1
    """
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
        raise ValueError(f"the all-pass pseudo plant needs count >= 1 zeros, got {count!r}")
    if not (np.isfinite(zero) and zero > 0):
        raise ValueError(f"the all-pass zero must be finite and > 0 rad/s, got {zero!r}")
    if isinstance(roll_off, bool) or not isinstance(roll_off, (int, np.integer)) or roll_off < 0:
        raise ValueError(f"roll_off must be an integer >= 0, got {roll_off!r}")
    c, r = float(zero), int(roll_off)
    p = 1.0
    if r:
        if roll_off_pole is None or not (np.isfinite(roll_off_pole) and roll_off_pole > 0):
            raise ValueError(f"roll_off_pole must be finite and > 0 rad/s, got {roll_off_pole!r}")
        p = float(roll_off_pole)
    system = control.tf([1.0], [1.0])
    for _ in range(int(count)):
        system = system * control.tf([-1.0, c], [1.0, c])
    for _ in range(r):
        system = system * control.tf([1.0], [1.0 / p, 1.0])
    label = f"P~ = ((c - s)/(c + s))^{int(count)}, c = {c:.6g} rad/s"
    if r:
        label += f", times 1/(s/{p:.4g} + 1)" + (f"^{r}" if r > 1 else "")
    poles = np.concatenate([np.full(int(count), -c, dtype=complex), np.full(r, -p, dtype=complex)])
    return PseudoPlant(np.full(int(count), c, dtype=complex), poles,
                       float((-1.0) ** int(count)) * p**r, system, None, label)


def validate_pseudo_plant(system: object) -> PseudoPlant:
    """Check a user pseudo plant: SISO, continuous, proper, stable, minimum phase.

    Parameters
    ----------
    system : control.TransferFunction or control.StateSpace
        The user's P~.

    Raises
    ------
    InvalidStructureError
        If P~ is not rational, is improper, unstable, or has a zero in the closed
        right half plane (then P~ RH-infinity misses stable Q with the same
        relative degree).
    """
    if isinstance(system, control.FrequencyResponseData):
        raise InvalidStructureError("pseudo_plant must be rational (TransferFunction or StateSpace)")
    try:
        weight = validate_weight(system, "pseudo_plant P~", allow_integrators=False, allow_improper=False)
    except InvalidWeightError as error:
        raise InvalidStructureError(str(error)) from error
    assert isinstance(weight, RationalWeight)
    bad = weight.zeros[weight.zeros.real >= 0.0]
    if bad.size:
        raise InvalidStructureError(
            f"pseudo_plant P~ has a zero at {bad[0]:.6g} (Re >= 0): it must be minimum "
            "phase, otherwise Q = P~ Y cannot reach every stable Q of its relative degree"
        )
    return PseudoPlant(weight.zeros.copy(), weight.poles.copy(), weight.gain, weight.system, None)


def pseudo_plant_relative_degree(relative_degree: int, robustness_excess: int,
                                 performance_biproper: bool) -> tuple[int, bool]:
    """rel(P~) for the route and whether the central controller gives exactly k.

    Parameters
    ----------
    relative_degree : int
        k of the structure.
    robustness_excess : int
        e, the excess of zeros over poles of W_TD (W_TD P~ must be proper: rel(P~) >= e).
    performance_biproper : bool
        Whether W_C(inf) != 0 (then D11 != 0).

    Returns
    -------
    kp : int
        Relative degree of the pseudo plant.
    central : bool
        True: the (strictly proper) central controller gives relative degree
        kp + 1 = k.  False: kp = k and a controller with feedthrough is needed.

    Notes
    -----
    D12' D11 = -gamma^2 W_C(inf)^2 P~(inf), so the central controller is strictly
    proper unless kp = 0 and W_C is biproper.  kp = k - 1 therefore works when
    k - 1 >= e and (k >= 2 or W_C is strictly proper).
    """
    kp = relative_degree - 1
    if kp >= robustness_excess and (kp >= 1 or not performance_biproper):
        return kp, True
    return relative_degree, False


def inverse_magnitude(plant: PseudoPlant, omega: ArrayLike) -> NDArray[np.float64]:
    """|P~(jw)^-1| at the given frequencies."""
    s = 1j * np.asarray(omega, dtype=float)
    value = np.full(s.shape, plant.gain, dtype=complex)
    for zero in plant.zeros:
        value = value * (s - zero)
    for pole in plant.poles:
        value = value / (s - pole)
    return np.abs(1.0 / value)
