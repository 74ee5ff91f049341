"""Two-inertia robot joint (ZFA01 axis 2L), motor-side position loop with a DOB.

Plant data: repository ``Sidewarehouse/ARCS6``, file ``robot/ZFA01/addon/ZFA01.hh``:
motor inertia Jm = 2.07e-4 kg m^2, motor damping
Dm = 8.1e-3 N m s/rad, load inertia Jl = 1.20 kg m^2, load damping Dl = 12.0, shaft
stiffness Ks = 1.12e4 N m/rad and damping Ds = 18.5 (load side), gear ratio 100,
torque constant Kt = 0.372 N m/A.

Model (all load-side quantities referred to the motor side by 1/100^2):

    theta_m / i = Kt Zl / (Zm Zl - (Ds s + Ks)^2),
    Zm = Jm s^2 + (Dm + Ds) s + Ks,   Zl = Jl s^2 + (Dl + Ds) s + Ks,

and its rigid-body part (Ks -> infinity) Pn = Kt / ((Jm + Jl) s^2 + (Dm + Dl) s),
relative degree 2.  The resonance is near 110-120 rad/s.  The perturbation set
scales the load inertia by {0.7, 1, 1.5} (payload) and the stiffness by {0.8, 1, 1.2};
every plant also carries a delay of 0.2 ms (computation and zero-order hold of a
sampled servo: the multiplicative error then reaches 2.6 near pi / 0.2 ms).

The weights were fitted by hand on a dense grid (their bounds are checked in the
test suite):

* W_T = 0.7 s (s + 130) (s/1500 + 1) / ((s^2 + 25.92 s + 11664)(s/7500 + 1)) covers
  |P e^(-s Td) / Pn - 1| of the whole perturbation set with a margin of at least 1.15;
* C = (0.025 s + 0.0625) / (0.03125 s + 1), a filtered PD with crossover near
  8 rad/s; ||W_T T0||_inf = 0.36 < 1 (the precondition of section 2.3);
* W_TD = W_E (1 + s/2000)^2 with W_E = 0.8 s (s + 164.5) (s/1500 + 1) /
  ((s^2 + 12.72 s + 11236)(s/7500 + 1)) >= 1.1 / E(w), so (23) holds strictly; the
  sharp peak at the resonance is what makes this case hard for classical filters,
  and the factor (1 + s/2000)^2 (improper by k = 2, allowed since W_TD Q stays
  proper) makes Q roll off at 40 dB/decade above 2000 rad/s for sensor noise (25);
* W_SD = (1/s)^(q+1) and W_C = 1.2 W_SD, since sup |1/(1 + L)| = 1.13 < 1.2 (27).
"""

from __future__ import annotations

import itertools

import control
import numpy as np

from .base import BenchmarkCase

__all__ = ["two_inertia_joint", "elastic_joint_plant"]

MOTOR_INERTIA = 2.07e-4
MOTOR_DAMPING = 8.1e-3
GEAR_RATIO = 100.0
LOAD_INERTIA = 1.20
LOAD_DAMPING = 12.0
SHAFT_STIFFNESS = 1.12e4
SHAFT_DAMPING = 18.5
TORQUE_CONSTANT = 0.372
#: Computation and hold delay of the sampled servo (s).
DELAY = 2e-4
#: Above this frequency (rad/s) W_TD asks Q to roll off like 1/s^2 (sensor noise).
NOISE_CORNER = 2000.0


def elastic_joint_plant(
    load_inertia_scale: float = 1.0,
    stiffness_scale: float = 1.0,
) -> control.TransferFunction:
    """Motor current to motor angle of the elastic joint, theta_m / i.

    Parameters
    ----------
    load_inertia_scale, stiffness_scale : float, optional
        Multipliers of the nominal load inertia and shaft stiffness.
    """
    referred = 1.0 / GEAR_RATIO**2
    jl = LOAD_INERTIA * load_inertia_scale * referred
    dl = LOAD_DAMPING * referred
    ks = SHAFT_STIFFNESS * stiffness_scale * referred
    ds = SHAFT_DAMPING * referred
    zm = np.array([MOTOR_INERTIA, MOTOR_DAMPING + ds, ks])
    zl = np.array([jl, dl + ds, ks])
    coupling = np.array([ds, ks])
    denominator = np.polysub(np.polymul(zm, zl), np.polymul(coupling, coupling))
    denominator[-1] = 0.0  # Zm(0) Zl(0) - Ks^2 = 0 exactly: the free rigid-body mode
    return control.tf(TORQUE_CONSTANT * zl, denominator)


def two_inertia_joint() -> BenchmarkCase:
    """The ZFA01 two-inertia joint case (see the module docstring)."""
    s = control.tf("s")
    referred = 1.0 / GEAR_RATIO**2
    inertia = MOTOR_INERTIA + LOAD_INERTIA * referred
    damping = MOTOR_DAMPING + LOAD_DAMPING * referred
    nominal = control.tf([TORQUE_CONSTANT], [inertia, damping, 0.0])
    scales = list(itertools.product((0.7, 1.0, 1.5), (0.8, 1.0, 1.2)))
    plants = tuple(elastic_joint_plant(j, k) for j, k in scales)
    labels = tuple(f"Jl x{j:g}, Ks x{k:g}" for j, k in scales)
    return BenchmarkCase(
        name="two_inertia_joint",
        title="ZFA01 two-inertia robot joint, motor-side position loop",
        source="Sidewarehouse/ARCS6 robot/ZFA01/addon/ZFA01.hh",
        nominal_plant=nominal,
        true_plant=elastic_joint_plant(),
        perturbed_plants=plants,
        perturbation_labels=labels,
        controller=(0.025 * s + 0.0625) / (0.03125 * s + 1),
        uncertainty_weight=0.7 * s * (s + 130) * (s / 1500 + 1)
        / ((s**2 + 25.92 * s + 11664) * (s / 7500 + 1)),
        robustness_weight=0.8 * s * (s + 164.5) * (s / 1500 + 1) * (s / NOISE_CORNER + 1) ** 2
        / ((s**2 + 12.72 * s + 11236) * (s / 7500 + 1)),
        sensitivity_crossover=1.0,
        performance_margin=1.2,
        relative_degree=2,
        delay=DELAY,
    )
