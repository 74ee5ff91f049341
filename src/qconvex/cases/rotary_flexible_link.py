"""Quanser SRV02 rotary flexible link, servo-angle loop with a DOB.

Link data (Quanser SRV02 rotary flexible link courseware):
length L = 0.381 m, mass m = 65 g, inertia about the pivot Jl = m L^2 / 3 =
3.145e-3 kg m^2, first (clamped) mode 3 Hz, so the stiffness is
Ks = (6 pi)^2 Jl = 1.118 N m/rad.

Servo (SRV02, high-gear configuration, with tachometer), from Quanser's
``config_srv02.m`` (Copyright 2010 Quanser Consulting Inc., functions
``set_srv02_constants``, ``calc_motor_and_gear_inertias`` and
``calc_eq_damping_inerta``; published with the SRV02 courseware):
Rm = 2.6 ohm, kt = 1.088 oz in/A = 7.683e-3 N m/A, km = 0.804 mV/rpm =
7.678e-3 V s/rad, gear ratio Kg = 14 x 5 = 70, gearbox efficiency 0.90, motor
efficiency 0.69, rotor + tachometer inertia Jm = 3.90e-7 + 7.06e-8 kg m^2,
gear inertias J24 + 2 J72 + J120 = 5.28e-5 kg m^2, the rotary-flexible-link
module's clamp Jl_ext = 5e-4 kg m^2 (Quanser's ``LOAD_TYPE = 'ROTFLEX'``), so
Jeq = Kg^2 Jm eta_g + Jg + Jl_ext = 2.584e-3 kg m^2 and Beq = 0.015 N m s/rad.

Model: input motor voltage V (as in Quanser's courseware), output servo angle
theta (the encoder, collocated), link deflection alpha, tip angle phi = theta + alpha:

    tau = eta_g eta_m kt Kg (V - Kg km theta') / Rm,
    Jeq theta'' + Beq theta' + Ks (theta - phi) + Bl (theta' - phi') = tau,
    Jl phi'' + Ks (phi - theta) + Bl (phi' - theta') = 0,

so theta / V = Kv Zl / (Zm Zl - (Bl s + Ks)^2) with Kv = eta_g eta_m kt Kg / Rm,
Zm = Jeq s^2 + (Beq + Be + Bl) s + Ks, Zl = Jl s^2 + Bl s + Ks and the back-EMF
damping Be = eta_g eta_m kt km Kg^2 / Rm = 0.069 N m s/rad.  Its rigid part
(Ks -> infinity) is the nominal plant

    Pn = Kv / ((Jeq + Jl) s^2 + (Beq + Be) s),   relative degree 2.

Assumptions (not from the sources): the link's structural damping is a damping
ratio of 0.02 of the clamped mode, Bl = 2 (0.02) sqrt(Ks Jl); the perturbation set
scales the link inertia (payload) by {1, 0.8, 1.2} and the stiffness by
{1, 0.8, 1.2} (9 plants, as for the two-inertia joint).  The back-EMF damps the
free mode strongly (poles near 23 rad/s, damping 0.27); the antiresonance at
3 Hz keeps the link's damping.

Outer controller and weights (from log-spaced scans, rounded to three or four
digits; the margins quoted are those of the rounded weights, checked by the test
suite):

* C = kp, a proportional controller with crossover wc = 4 rad/s (below the
  14.7 rad/s pole of Pn the plant is an integrator); phase margin 75 deg,
  sup |1/(1 + L)| = 1.17.
* W_T = 1.67 s (s + 3) / (s^2 + 13.72 s + 522.6) (a resonance at 22.9 rad/s with
  damping 0.3): among k s (s + z)/(s^2 + 2 zeta w s + w^2), the one least
  conservative over 5..200 rad/s with |W_T(3j)| <= 0.045 after scaling k to cover
  the envelope with a margin of 1.2.  It tends to 1.67 > 1.2 x 1.22, where
  Jl/Jeq = 1.22 is the high-frequency error of the rigid model.  Coverage margin 1.20.
* ||W_T T0||_inf = 0.31 < 1 (section 2.3).
* W_TD = W_E (1 + s/200)^2 with W_E = 2.28 s^2 / (s^2 + 4.368 s + 477.0)
  (resonance at 21.84 rad/s, damping 0.1): W_E is the smallest |W_E(6j)| among
  k s (s + z)/(s^2 + 2 zeta w s + w^2) (z = 0 allowed) with |W_E^-1| <= E / 1.1;
  min over w of E |W_TD| is 1.10, (23).  The factor (1 + s/200)^2 (improper by
  k = 2, allowed) makes Q roll off at 40 dB/decade above 200 rad/s for sensor noise
  (25): without it W_E tends to 2.28 and a free-numerator Q may stay at |Q| = 0.44
  up to 1e4 rad/s (measured with method="socp"), legal but useless for a DOB.
  W_TD forces |Q| below 0.09 at 22 rad/s: the link resonance limits the DOB
  bandwidth to a few rad/s.
* W_SD = (w_s/s)^(q+1) with w_s = wc = 4 rad/s, W_C = 1.25 W_SD (1.25 > 1.17, (27)).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import control
import numpy as np

from .base import BenchmarkCase

__all__ = ["Srv02Parameters", "LinkParameters", "SRV02", "LINK", "flexible_link_plant", "rotary_flexible_link"]

_OZ_IN_TO_NM = 0.2780139 * 0.0254  # Quanser's K_OZ2N * K_IN2M
_RPM_PER_RAD_PER_S = 60.0 / (2.0 * np.pi)  # Quanser's K_RDPS2RPM


def _gear_inertia(mass: float, diameter_inches: float) -> float:
    radius = diameter_inches / 2.0 * 0.0254
    return mass * radius**2 / 2.0


@dataclass(frozen=True)
class Srv02Parameters:
    """SRV02 constants (Quanser config_srv02.m: high gear, tachometer, ROTFLEX load).

    Attributes
    ----------
    resistance, torque_constant, back_emf_constant : float
        Rm [ohm], kt [N m/A], km [V s/rad].
    gear_ratio, gear_efficiency, motor_efficiency : float
        Kg, eta_g, eta_m.
    motor_inertia, gear_inertia, load_inertia : float
        Jm (rotor + tachometer), J24 + 2 J72 + J120, Jl_ext [kg m^2].
    viscous_damping : float
        Beq [N m s/rad] seen at the load shaft.
    """

    resistance: float = 2.6
    torque_constant: float = 1.088 * _OZ_IN_TO_NM
    back_emf_constant: float = 0.804 / 1000.0 * _RPM_PER_RAD_PER_S
    gear_ratio: float = 14.0 * 5.0
    gear_efficiency: float = 0.90
    motor_efficiency: float = 0.69
    motor_inertia: float = (5.523e-5 + 1e-5) * _OZ_IN_TO_NM
    gear_inertia: float = (_gear_inertia(0.005, 0.5) + 2 * _gear_inertia(0.030, 1.5)
                           + _gear_inertia(0.083, 2.5))
    load_inertia: float = 0.0005
    viscous_damping: float = 15e-3

    @property
    def equivalent_inertia(self) -> float:
        """Jeq = Kg^2 Jm eta_g + Jg + Jl_ext (kg m^2)."""
        return self.gear_ratio**2 * self.motor_inertia * self.gear_efficiency + self.gear_inertia + self.load_inertia

    @property
    def voltage_gain(self) -> float:
        """Kv = eta_g eta_m kt Kg / Rm (N m/V)."""
        return self.gear_efficiency * self.motor_efficiency * self.torque_constant * self.gear_ratio / self.resistance

    @property
    def total_damping(self) -> float:
        """Beq + Be, Be = eta_g eta_m kt km Kg^2 / Rm the back-EMF damping (N m s/rad)."""
        back_emf = self.voltage_gain * self.back_emf_constant * self.gear_ratio
        return self.viscous_damping + back_emf


@dataclass(frozen=True)
class LinkParameters:
    """The flexible link (Quanser courseware, see the module notes) and its assumed damping ratio.

    Attributes
    ----------
    length, mass : float
        L [m], m [kg].
    frequency_hz : float
        First clamped mode [Hz].
    damping_ratio : float
        Structural damping ratio of that mode (assumed).
    """

    length: float = 0.381
    mass: float = 0.065
    frequency_hz: float = 3.0
    damping_ratio: float = 0.02

    @property
    def inertia(self) -> float:
        """Jl = m L^2 / 3 (kg m^2)."""
        return self.mass * self.length**2 / 3.0

    @property
    def stiffness(self) -> float:
        """Ks = (2 pi f)^2 Jl (N m/rad)."""
        return (2.0 * np.pi * self.frequency_hz) ** 2 * self.inertia


SRV02 = Srv02Parameters()
LINK = LinkParameters()
CROSSOVER = 4.0
#: Above this frequency (rad/s) W_TD asks Q to roll off like 1/s^2 (sensor noise).
NOISE_CORNER = 200.0


def flexible_link_plant(link_inertia_scale: float = 1.0, stiffness_scale: float = 1.0) -> control.TransferFunction:
    """Motor voltage to servo angle, theta / V, of the SRV02 with the flexible link.

    Parameters
    ----------
    link_inertia_scale, stiffness_scale : float, optional
        Multipliers of Jl and Ks (the link damping Bl follows at damping ratio 0.02).

    Returns
    -------
    control.TransferFunction
        Order 4 with a free rigid-body pole at s = 0, relative degree 2.
    """
    jl, ks = LINK.inertia * link_inertia_scale, LINK.stiffness * stiffness_scale
    bl = 2.0 * LINK.damping_ratio * np.sqrt(ks * jl)
    zm = np.array([SRV02.equivalent_inertia, SRV02.total_damping + bl, ks])
    zl = np.array([jl, bl, ks])
    coupling = np.array([bl, ks])
    denominator = np.polysub(np.polymul(zm, zl), np.polymul(coupling, coupling))
    denominator[-1] = 0.0  # Zm(0) Zl(0) - Ks^2 = 0 exactly: the free rigid-body mode
    return control.tf(SRV02.voltage_gain * zl, denominator)


def rotary_flexible_link() -> BenchmarkCase:
    """The rotary flexible link case (see the module docstring)."""
    nominal = control.tf([SRV02.voltage_gain],
                         [SRV02.equivalent_inertia + LINK.inertia, SRV02.total_damping, 0.0])
    scales = list(itertools.product((1.0, 0.8, 1.2), (1.0, 0.8, 1.2)))
    plants = tuple(flexible_link_plant(j, k) for j, k in scales)
    labels = tuple(f"Jl x{j:g}, Ks x{k:g}" for j, k in scales)
    s = control.tf("s")
    return BenchmarkCase(
        name="rotary_flexible_link",
        title="Quanser SRV02 rotary flexible link, servo-angle loop",
        source=("Quanser SRV02 rotary flexible link courseware; "
                "SRV02 parameters from Quanser config_srv02.m (2010)"),
        nominal_plant=nominal,
        true_plant=plants[0],
        perturbed_plants=plants,
        perturbation_labels=labels,
        controller=control.tf([1.0 / abs(nominal(1j * CROSSOVER))], [1.0]),
        uncertainty_weight=1.67 * s * (s + 3.0) / (s**2 + 13.72 * s + 522.6),
        robustness_weight=2.28 * s**2 * (s / NOISE_CORNER + 1) ** 2 / (s**2 + 4.368 * s + 477.0),
        sensitivity_crossover=CROSSOVER,
        performance_margin=1.25,
        relative_degree=2,
        notes="Link damping ratio 0.02 and the perturbation set are assumptions.",
    )
