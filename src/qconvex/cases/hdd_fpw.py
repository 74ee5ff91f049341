"""Hard-disk drive, Franklin-Powell-Workman model (MathWorks "Digital Servo Control of a Hard-Disk Drive").

Source: G. F. Franklin, J. D. Powell, M. Workman, *Digital Control of Dynamic
Systems*, 3rd ed., chapter 14, as used in the MathWorks Control System Toolbox
example "Digital Servo Control of a Hard-Disk Drive"
(https://mathworks.com/help/control/ug/digital-servo-control-of-a-hard-disk-drive.html).
Input: voice-coil current; output: position error signal
in % of track width:

    G(s) = Gr(s) Gf(s),  Gr(s) = e^(-1e-5 s) 1e6 / (s (s + 12.5)),
    Gf(s) = sum_{i=1}^{4} w_i (a_i s + b_i w_i) / (s^2 + 2 zeta_i w_i s + w_i^2),

(a, b, zeta, f [Hz]) = (1.15e-5, -5.75e-3, 0.05, 70), (0, 0.0230, 0.005, 2200),
(0, 0.8185, 0.05, 4000), (0.0273, 0.1642, 0.005, 9000), w_i = 2 pi f_i.
Gf(0) = sum b_i = 0.99995, so the rigid-body part is Pn = 1e6 / (s (s + 12.5)),
minimum phase with relative degree 2 (the elastic G has relative degree 3).
The delay of 1e-5 s is :attr:`BenchmarkCase.delay`.

Perturbation set (assumed: the example studies the nominal model only):
all four mode frequencies scaled together by {1, 0.9, 1.1}, all damping ratios by
{1, 0.5, 2}, and the loop gain by {1, 1.1, 0.9} (the +-10 % of the NSS benchmark):
27 plants.

Outer controller and weights (from log-spaced scans, rounded to three or four
digits; the margins quoted are those of the rounded weights, checked by the test
suite on a dense grid and between grid points):

* C = lead with crossover wc = 1000 rad/s (159 Hz) and ratio 10 (zero at 316,
  pole at 3162 rad/s), |Pn C(j wc)| = 1; phase margin 56 deg,
  sup |1/(1 + L)| = 1.27.  Pn has an integrator, so no PI part is needed.
* W_T = 0.22 ((s/3700 + 1)/(s/27000 + 1))^3: among k ((s/z + 1)/(s/p + 1))^r with
  r <= 3 and plateau <= 100, the one with the smallest |W_T| at 3000 rad/s after
  scaling k to cover the envelope of |P/Pn - 1| with a margin of 1.2 (the floor
  0.22 covers the gain change and the 70 Hz mode, 0.19).  Coverage margin 1.22.
* ||W_T T0||_inf = 0.29 < 1 (section 2.3).
* W_TD = s/(s + 280) * 0.42 ((s/4210 + 1)/(s/27500 + 1))^3: smallest |W_TD| at
  4000 rad/s among s/(s + w0) k ((s/z + 1)/(s/p + 1))^r with |W_TD^-1| <= E / 1.1;
  min over w of E |W_TD| is 1.13, so (23) holds strictly.
* W_SD = (w_s/s)^(q+1) with w_s = wc = 1000 rad/s, W_C = 1.35 W_SD (1.35 > 1.27, (27)).
"""

from __future__ import annotations

import itertools

import control
import numpy as np

from .base import BenchmarkCase
from .modal import Mode, modal_sum
from .shapes import band_rise, high_pass, lead

__all__ = ["FPW_MODES", "FPW_DELAY", "fpw_plant", "hdd_fpw"]

#: (a_i, b_i, zeta_i, f_i [Hz]) of the four flexible modes.
FPW_MODES: tuple[tuple[float, float, float, float], ...] = (
    (1.15e-5, -5.75e-3, 0.05, 70.0),
    (0.0, 0.0230, 0.005, 2200.0),
    (0.0, 0.8185, 0.05, 4000.0),
    (0.0273, 0.1642, 0.005, 9000.0),
)
#: Rigid-body gain and pole of Gr = K / (s (s + a)).
RIGID_GAIN = 1e6
RIGID_POLE = 12.5
#: Transport delay of Gr (s).
FPW_DELAY = 1e-5
#: Perturbation set (assumed): frequency, damping and loop-gain multipliers.
FREQUENCY_SCALES = (1.0, 0.9, 1.1)
DAMPING_SCALES = (1.0, 0.5, 2.0)
GAIN_SCALES = (1.0, 1.1, 0.9)
CROSSOVER = 1000.0
LEAD_RATIO = 10.0


def fpw_plant(frequency_scale: float = 1.0, damping_scale: float = 1.0,
              gain_scale: float = 1.0) -> control.TransferFunction:
    """Gr(s) Gf(s) without the delay, with the modes' frequencies/dampings scaled.

    Parameters
    ----------
    frequency_scale, damping_scale, gain_scale : float, optional
        Multipliers of every w_i, every zeta_i, and of the overall gain.

    Returns
    -------
    control.TransferFunction
        Order 10, relative degree 3.
    """
    modes = []
    for a, b, zeta, hertz in FPW_MODES:
        w = 2.0 * np.pi * hertz * frequency_scale
        modes.append(Mode(w, zeta * damping_scale, (a * w, b * w * w)))
    rigid = control.tf([RIGID_GAIN * gain_scale], [1.0, RIGID_POLE, 0.0])
    return rigid * modal_sum(tuple(modes))


def hdd_fpw() -> BenchmarkCase:
    """The Franklin-Powell-Workman HDD case (see the module docstring)."""
    nominal = control.tf([RIGID_GAIN], [1.0, RIGID_POLE, 0.0])
    scales = list(itertools.product(GAIN_SCALES, FREQUENCY_SCALES, DAMPING_SCALES))
    plants = tuple(fpw_plant(f, z, g) for g, f, z in scales)
    labels = tuple(f"w x{f:g}, zeta x{z:g}, gain x{g:g}" for g, f, z in scales)
    return BenchmarkCase(
        name="hdd_fpw",
        title="Hard-disk drive, Franklin-Powell-Workman model (MathWorks example)",
        source=("Franklin, Powell & Workman, Digital Control of Dynamic Systems, ch. 14; "
                "MathWorks example 'Digital Servo Control of a Hard-Disk Drive'"),
        nominal_plant=nominal,
        true_plant=plants[0],
        perturbed_plants=plants,
        perturbation_labels=labels,
        controller=lead(nominal, CROSSOVER, LEAD_RATIO),
        uncertainty_weight=band_rise(0.22, 3700.0, 27000.0, 3),
        robustness_weight=high_pass(280.0) * band_rise(0.42, 4210.0, 27500.0, 3),
        sensitivity_crossover=CROSSOVER,
        performance_margin=1.35,
        relative_degree=2,
        notes="Perturbation set assumed (frequencies +-10 %, damping x0.5/x2, gain +-10 %).",
        delay=FPW_DELAY,
    )
