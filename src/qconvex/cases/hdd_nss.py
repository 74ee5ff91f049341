"""Hard-disk drive, NSS/MSS HDD benchmark (Hirata & Hara, IEEJ), versions 1 and 2.

Source: the HDD benchmark problem of the IEEJ technical committee (M. Hirata,
T. Hara; MSS/HDD benchmark working group), repository ``macs-lab/NSS-HDD-Benchmark``
(commit 11e873a0c04d44810dcb32b700b64593a9fa8f24): parameter files
``hdd_plantparam_v1.m`` and ``hdd_plantparam_v2.m``, model construction
``SetPlantModel.m`` and ``make_plant.m``, loop-gain perturbation as applied in
``example1/evperf.m``.

Model (track-following mode, ``options.seekmode = 0``), input current [A], output
position [track]:

    P(s) = (Kg / Tp) e^(-Td s) sum_i g_i / (s^2 + 2 zeta_i w_i s + w_i^2),  w_i = 2 pi f_i,

m = 1e-3 kg, Tp = 2.54e-7 m, Kf = 0.9512 N/A (v1) or 1.0 N/A (v2), Kg = Kf / m,
Td = 10 us, Ts = 60 / 7200 / 220 s (37.9 us).  The benchmark's nominal model ``Pn``
is the first (90 Hz, zeta = 0.5) mode alone; it is minimum phase with relative
degree 2 and is the Pn the DOB inverts here.  The benchmark attaches the input
delay to Pn as well; here Pn is delay-free and the delay is part of the uncertainty.

Perturbation set, exactly as the benchmark builds it: every row of ``pert_idx``
(10 rows for v1, 18 for v2) selects rows of ``DeltaFn``, ``DeltaZeta`` and
``DeltaGain`` (multiplicative changes of f_i, zeta_i, g_i), and each of those plants
is taken with the loop-gain change ``DeltaKp`` in {0, +10 %, -10 %} (``evperf.m``
multiplies the plant by 1 + DeltaKp): 30 plants for v1, 54 for v2.  In words,
v1 moves the mode frequencies by +-5..15 % (and flips the sign of the 3 and
5 kHz modes); v2 moves them by +0.5..2.5 % or -2..-5 %, halves or doubles the
damping of the last three modes, flips the sign of the 3 and 5 kHz modes and
raises the 4.1 kHz mode's gain by 20 %.

The plants are built as modal sums (:mod:`qconvex.cases.modal`), not as products of
coefficient polynomials (the gains reach 3.9e9 and the modes 1e5 rad/s).

Outer controller and weights (the numbers below come from the log-spaced scans
described, rounded to three or four digits; the margins quoted are those of the
rounded weights, and the test suite checks every bound on a dense grid that contains each plant's
resonance frequencies, and on continuous frequency where the check is a norm):

* C: PI-lead, C = k (s + wi)/s (s/wz + 1)/(s/wp + 1), crossover wc = 1600 rad/s
  (255 Hz), lead ratio wp/wz = 4, wi = wc/8; |Pn C(j wc)| = 1 sets k.  Pn has no
  integrator (the 90 Hz spring mode), hence the PI part.  No notch filters: the
  crossover stays more than a decade below the first uncertainty band (3.5 kHz),
  unlike the benchmark's PID + notch-filter example (about 1 kHz).  Phase margin 52 deg, sup |1/(1+L)| = 1.40.
* W_T (v1) = 0.17 ((s/3940 + 1)/(s/19300 + 1))^4: flat 0.17 (the +-10 % gain)
  up to the band, plateau 98 above 20 krad/s.  Among k ((s/z + 1)/(s/p + 1))^r,
  r <= 4, with plateau <= 100, the one with the smallest |W_T| at 8000 rad/s after
  scaling k to cover the envelope with a margin of 1.2.  Conservative between
  5 and 20 krad/s: the envelope jumps from 3 to 28 between 3.0 and 3.5 kHz and no
  low-order weight follows it.  Coverage margin (min |W_T| / max |Delta|): 1.19.
* W_T (v2) = 0.16 ((s/3680 + 1)/(s/15600 + 1))^4 times three resonance bumps
  (:func:`~qconvex.cases.shapes.resonance_bump`) centred on the 7.0, 12.3 and
  16.4 kHz bands (centre frequencies 6947, 12207, 16276 Hz, numerator/denominator
  damping 0.09/0.015, 0.15/0.015, 0.15/0.015): the halved damping of these modes
  makes |P/Pn - 1| peak at 110, 220 and 220, which a plateau cannot cover without
  ruining the band below.  Coverage margin: 1.25.
* ||W_T T0||_inf: 0.35 (v1), 0.65 (v2) < 1, the precondition of section 2.3.
* W_TD (v1) = s/(s + 1300) * 0.47 ((s/4210 + 1)/(s/17500 + 1))^4, W_TD (v2) =
  s/(s + 900) * 0.44 ((s/4670 + 1)/(s/21750 + 1))^4 times the same three bumps:
  among s/(s + w0) k ((s/z + 1)/(s/p + 1))^r with k scaled so that
  |W_TD^-1| <= E / 1.1, the smallest |W_TD| at 5000 rad/s.  The high-pass factor
  follows E(w) -> inf at DC (|L| -> inf); without it the floor k ~ 0.45 makes the
  classical q = 2 filters (|Q| peaks near 2.5) infeasible.  Min over w of E |W_TD|:
  1.12 for both, so (23) holds strictly.
* Sampling (Ts = 37.9 us, Nyquist 83 krad/s) is not modelled here (the sampled
  design of :mod:`qconvex.sampled` takes it into account); as a first-order
  stand-in for the zero-order hold, W_T still covers the set with the
  delay Td + Ts/2 (margins 1.18 for v1, 1.22 for v2; checked in the tests).
* W_SD = (w_s/s)^(q+1) with w_s = wc = 1600 rad/s (gamma > 1 means the DOB
  rejects disturbances beyond the outer-loop bandwidth), W_C = 1.5 W_SD
  (1.5 > 1.40, (27)).
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from numpy.typing import NDArray

from .base import BenchmarkCase
from .modal import hertz_modes, modal_sum
from .shapes import band_rise, high_pass, pi_lead, resonance_bump

__all__ = ["NssParameters", "NSS_V1", "NSS_V2", "nss_plant_set", "hdd_nss_v1", "hdd_nss_v2"]

SOURCE = ("macs-lab/NSS-HDD-Benchmark (commit 11e873a), hdd_plantparam_v{version}.m, "
          "SetPlantModel.m, make_plant.m, example1/evperf.m")


@dataclass(frozen=True)
class NssParameters:
    """The contents of one ``hdd_plantparam_v*.m`` file (SI units, Hz).

    Attributes
    ----------
    version : int
        1 or 2.
    mass, track_pitch, force_constant : float
        m [kg], Tp [m], Kf [N/A]; the input gain is Kf / m / Tp [track/(s^2 A)].
    delay : float
        Td [s].
    rpm, servo_sectors : float
        Spindle speed and sectors per track; Ts = 60 / rpm / servo_sectors.
    frequencies, dampings, gains : tuple of float
        MechFn0 [Hz], MechZeta0, MechGain0.
    frequency_changes, damping_changes, gain_changes : tuple of tuple of float
        Rows of DeltaFn, DeltaZeta, DeltaGain (fractions, not percent).
    perturbation_index : tuple of tuple of int
        Rows of pert_idx, 1-based as in the MATLAB file.
    loop_gain_changes : tuple of float
        DeltaKp (fractions).
    """

    version: int
    mass: float
    track_pitch: float
    force_constant: float
    delay: float
    rpm: float
    servo_sectors: float
    frequencies: tuple[float, ...]
    dampings: tuple[float, ...]
    gains: tuple[float, ...]
    frequency_changes: tuple[tuple[float, ...], ...]
    damping_changes: tuple[tuple[float, ...], ...]
    gain_changes: tuple[tuple[float, ...], ...]
    perturbation_index: tuple[tuple[int, int, int], ...]
    loop_gain_changes: tuple[float, ...] = (0.0, 0.10, -0.10)

    @property
    def input_gain(self) -> float:
        """Kg / Tp = Kf / (m Tp) in track / (s^2 A)."""
        return self.force_constant / self.mass / self.track_pitch

    @property
    def sampling_time(self) -> float:
        """Ts = 60 / rpm / servo_sectors (s)."""
        return 60.0 / self.rpm / self.servo_sectors


def _percent(rows: tuple[tuple[float, ...], ...]) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(value / 100.0 for value in row) for row in rows)


NSS_V1 = NssParameters(
    version=1, mass=1e-3, track_pitch=2.54e-7, force_constant=0.9512, delay=10.0e-6,
    rpm=7200.0, servo_sectors=220.0,
    frequencies=(90.0, 4100.0, 8200.0, 12300.0, 16400.0, 3000.0, 5000.0),
    dampings=(0.5, 0.02, 0.02, 0.02, 0.02, 0.005, 0.001),
    gains=(1.0, -1.0, 1.0, -1.0, 1.0, 0.01, 0.03),
    frequency_changes=_percent((
        (0, 0, 0, 0, 0, 0, 0),
        (0, 15, 15, 10, 10, 5, 5),
        (0, -15, -15, -10, -10, -5, -5),
        (0, 15, -15, -10, 10, 5, 5),
        (0, -15, 15, 10, -10, -5, -5),
    )),
    damping_changes=_percent(((0, 0, 0, 0, 0, 0, 0),)),
    gain_changes=_percent((
        (0, 0, 0, 0, 0, 0, 0),
        (0, 0, 0, 0, 0, -200, -200),
    )),
    perturbation_index=(
        (1, 1, 1), (1, 1, 2), (2, 1, 1), (2, 1, 2), (3, 1, 1),
        (3, 1, 2), (4, 1, 1), (4, 1, 2), (5, 1, 1), (5, 1, 2),
    ),
)

NSS_V2 = NssParameters(
    version=2, mass=1e-3, track_pitch=2.54e-7, force_constant=1.0, delay=10.0e-6,
    rpm=7200.0, servo_sectors=220.0,
    frequencies=(90.0, 3000.0, 4100.0, 5000.0, 7000.0, 12300.0, 16400.0),
    dampings=(0.5, 0.01, 0.03, 0.01, 0.01, 0.005, 0.005),
    gains=(1.0, -0.01, -1.0, 0.3, -1.0, 1.0, -1.0),
    frequency_changes=_percent((
        (0, 0, 0, 0, 0, 0, 0),
        (0, 1, 2.5, 0.5, 0.5, 0.5, 0.5),
        (0, -2, -5, -2, -2, -2, -2),
    )),
    damping_changes=_percent((
        (0, 0, 0, 0, 0, 0, 0),
        (0, 0, 0, 0, -50, -50, -50),
        (0, 0, 0, 0, 100, 100, 100),
    )),
    gain_changes=_percent((
        (0, 0, 0, 0, 0, 0, 0),
        (0, -200, 20, -200, 0, 0, 0),
    )),
    perturbation_index=tuple(
        (f, z, g) for f in (1, 2, 3) for z in (1, 2, 3) for g in (1, 2)
    ),
)


def _scaled(values: tuple[float, ...], changes: tuple[float, ...]) -> NDArray[np.float64]:
    return np.asarray(values) * (1.0 + np.asarray(changes))


def nss_plant_set(parameters: NssParameters) -> tuple[control.TransferFunction, tuple, tuple]:
    """Nominal model and perturbation set of the benchmark (delay-free parts).

    Parameters
    ----------
    parameters : NssParameters
        :data:`NSS_V1` or :data:`NSS_V2`.

    Returns
    -------
    nominal : control.TransferFunction
        (Kg / Tp) g_1 / (s^2 + 2 zeta_1 w_1 s + w_1^2), the benchmark's ``Pn``.
    plants : tuple of control.TransferFunction
        One plant per (DeltaKp, pert_idx row), DeltaKp outermost; the first is the
        full-order nominal model ``Pf``.
    labels : tuple of str
        Which rows of DeltaFn/DeltaZeta/DeltaGain (1-based) and which DeltaKp.
    """
    p = parameters
    nominal = modal_sum(hertz_modes(p.frequencies[:1], p.dampings[:1], p.gains[:1]), p.input_gain)
    plants, labels = [], []
    for loop_change in p.loop_gain_changes:
        for fn_row, zeta_row, gain_row in p.perturbation_index:
            modes = hertz_modes(
                _scaled(p.frequencies, p.frequency_changes[fn_row - 1]),
                _scaled(p.dampings, p.damping_changes[zeta_row - 1]),
                _scaled(p.gains, p.gain_changes[gain_row - 1]),
            )
            plants.append(modal_sum(modes, p.input_gain * (1.0 + loop_change)))
            labels.append(f"DeltaFn row {fn_row}, DeltaZeta row {zeta_row}, "
                          f"DeltaGain row {gain_row}, DeltaKp {loop_change:+.0%}")
    return nominal, tuple(plants), tuple(labels)


#: Outer loop (both versions): crossover (rad/s), lead ratio, wc / wi.
CROSSOVER = 1600.0
LEAD_RATIO = 4.0
INTEGRAL_RATIO = 8.0
#: The three resonance bumps of W_T and W_TD for v2: (centre Hz, zn, zd).
V2_BUMPS = ((6947.0, 0.09, 0.015), (12207.0, 0.15, 0.015), (16276.0, 0.15, 0.015))


def _bumps() -> control.TransferFunction:
    product = control.tf([1.0], [1.0])
    for hertz, numerator_damping, denominator_damping in V2_BUMPS:
        product = product * resonance_bump(2.0 * np.pi * hertz, numerator_damping, denominator_damping)
    return product


def _nss_case(parameters: NssParameters, uncertainty_weight: control.TransferFunction,
              robustness_weight: control.TransferFunction, notes: str) -> BenchmarkCase:
    nominal, plants, labels = nss_plant_set(parameters)
    version = parameters.version
    return BenchmarkCase(
        name=f"hdd_nss_v{version}",
        title=f"Hard-disk drive, NSS/MSS HDD benchmark v{version} (track following)",
        source=SOURCE.format(version=version),
        nominal_plant=nominal,
        true_plant=plants[0],
        perturbed_plants=plants,
        perturbation_labels=labels,
        controller=pi_lead(nominal, CROSSOVER, LEAD_RATIO, INTEGRAL_RATIO),
        uncertainty_weight=uncertainty_weight,
        robustness_weight=robustness_weight,
        sensitivity_crossover=CROSSOVER,
        performance_margin=1.5,
        relative_degree=2,
        notes=notes,
        delay=parameters.delay,
        sampling_time=parameters.sampling_time,
    )


def hdd_nss_v1() -> BenchmarkCase:
    """The NSS HDD benchmark, version 1 (see the module docstring)."""
    return _nss_case(
        NSS_V1,
        uncertainty_weight=band_rise(0.17, 3940.0, 19300.0, 4),
        robustness_weight=high_pass(1300.0) * band_rise(0.47, 4210.0, 17500.0, 4),
        notes="W_T conservative between 5 and 20 krad/s (see the module docstring).",
    )


def hdd_nss_v2() -> BenchmarkCase:
    """The NSS HDD benchmark, version 2 (see the module docstring)."""
    bumps = _bumps()
    return _nss_case(
        NSS_V2,
        uncertainty_weight=band_rise(0.16, 3680.0, 15600.0, 4) * bumps,
        robustness_weight=high_pass(900.0) * band_rise(0.44, 4670.0, 21750.0, 4) * bumps,
        notes="W_T and W_TD carry resonance bumps at 7.0, 12.3 and 16.4 kHz.",
    )
