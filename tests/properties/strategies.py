"""Hypothesis strategies: random admissible (and infeasible) DOB design problems.

Every strategy returns a :class:`Case`: the problem, the structure Omega(n, k, q)
and a short text that rebuilds it (printed by hypothesis on failure, and kept in the
failure log of the thorough profile).

Admissible problems (:func:`inner_loop_cases`, :func:`sampled_cases`)
---------------------------------------------------------------------
* structure: q in {0, 1, 2}, k in {1, ..., 4}, n in {k + q, ..., 8} (or n = k + q
  for the classical methods);
* W_C: r in {0, q + 1} exact integrators (r in 1..q too when the method is not the
  H-infinity one, which needs q + 1 or none), a regularised integral weight
  (w_c / (s + lambda))^(q+1) of (8), or a low-pass ``makeweight``; times lead/lag or
  lightly damped second-order factors up to order 3, corners spread over four
  decades around a crossover w_c in [1e-2, 1e4] rad/s;
* W_TD: stable, order 1-3, |W_TD(0)| in [1e-4, 1e-1] (so every family's peak of
  |Q|, at most 5.5 for q = 2, k = 4, fits under 1 at a low bandwidth: the problems
  are feasible for every method), improper by e <= min(k, 2) or proper, with real or
  complex corners spread over four decades above the crossover of W_C / 10;
* sampled: the same continuous weights discretised by Tustin
  (:func:`qconvex.sampled.tustin_weight`), or the exact discrete integral weight,
  with every corner at most a fifth of the Nyquist frequency pi/Ts.

Infeasible problems (:func:`infeasible_cases`)
----------------------------------------------
Every Q of Omega(n, k, q) has Q(0) = 1 (Q(z = 1) = 1 sampled), so |W_TD(0)| >= 1
makes ||W_TD Q||_inf < 1 impossible for every filter of every structure (the weight
may dip below 1 elsewhere).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control
from hypothesis import settings
from hypothesis import strategies as st

from qconvex import InnerLoopProblem, Structure, integral_weight, makeweight
from qconvex.sampled import SampledProblem, discrete_integral_weight, tustin_weight

__all__ = [
    "Case",
    "examples",
    "structures",
    "performance_weights",
    "robustness_weights",
    "inner_loop_cases",
    "sampled_cases",
    "infeasible_cases",
    "time_limits",
]

#: Largest order, relative degree and internal-model order generated (issue 7).
MAX_ORDER, MAX_RELATIVE_DEGREE, MAX_INTERNAL_MODEL = 8, 4, 2
#: Examples per test in the default (ci) profile, against which per-test budgets scale.
CI_EXAMPLES = 12


def examples(ci: int) -> int:
    """Examples for a test: ``ci`` under the ci profile, scaled up with a larger profile.

    Parameters
    ----------
    ci : int
        The test's budget in the ci profile (12 examples by default).

    Returns
    -------
    int
        ``ci * max_examples / 12`` of the loaded profile, at least 1 (e.g. the thorough
        profile's 400 examples give 33 ``ci``).
    """
    return max(1, round(ci * settings.default.max_examples / CI_EXAMPLES))


@dataclass(frozen=True)
class Case:
    """A random design problem.

    Attributes
    ----------
    problem : InnerLoopProblem or SampledProblem
    structure : Structure
    text : str
        Python-like description of the weights (for failure reports).
    corners : tuple of float
        Frequencies (rad/s) where the weights act (for dense-grid checks).
    """

    problem: object
    structure: Structure
    text: str
    corners: tuple[float, ...] = field(default=())

    def __repr__(self) -> str:
        return f"Case({self.structure}, {self.text})"


def _log_uniform(low: float, high: float):
    """Floats 10^u with u uniform in [log10 low, log10 high] (drawn on a 1e-3 grid of u)."""
    lo, hi = math.log10(low), math.log10(high)
    steps = int(round((hi - lo) * 1000))
    return st.integers(0, steps).map(lambda i: 10.0 ** (lo + (hi - lo) * i / steps))


@st.composite
def structures(draw, classical: bool = False, max_order: int = MAX_ORDER, min_relative_degree: int = 1):
    """Omega(n, k, q) with q <= 2, k <= 4, n <= ``max_order`` (n = k + q if ``classical``)."""
    q = draw(st.integers(0, MAX_INTERNAL_MODEL))
    k = draw(st.integers(min_relative_degree, min(MAX_RELATIVE_DEGREE, max_order - q)))
    n = k + q if classical else draw(st.integers(k + q, max_order))
    return Structure(n, k, q)


def _first_order(corner_zero: float, corner_pole: float) -> control.TransferFunction:
    return control.tf([1.0 / corner_zero, 1.0], [1.0 / corner_pole, 1.0])


def _second_order(numerator: tuple[float, float] | None,
                  denominator: tuple[float, float] | None) -> control.TransferFunction:
    """((s/wz)^2 + 2 zz s/wz + 1) / ((s/wp)^2 + 2 zp s/wp + 1); None: the factor 1."""
    num = [1.0] if numerator is None else [1.0 / numerator[0] ** 2, 2 * numerator[1] / numerator[0], 1.0]
    den = [1.0] if denominator is None else [1.0 / denominator[0] ** 2, 2 * denominator[1] / denominator[0],
                                             1.0]
    return control.tf(num, den)


@st.composite
def performance_weights(draw, q: int, hinf: bool = False):
    """(W_C, text, corners, order) of order 1-3 with r in {0, q + 1} (or 1..q) integrators."""
    crossover = draw(_log_uniform(1e-2, 1e4))
    kinds = ["integrators", "integrators", "regularised", "lowpass"]
    if not hinf and q > 0:
        kinds.append("fewer integrators")
    kind = draw(st.sampled_from(kinds))
    corners = [crossover]
    if kind == "integrators":
        weight, order, text = integral_weight(q, crossover), q + 1, f"integral_weight({q}, {crossover!r})"
    elif kind == "fewer integrators":
        r = draw(st.integers(1, q))
        weight, order = integral_weight(r - 1, crossover), r
        text = f"integral_weight({r - 1}, {crossover!r})"
    elif kind == "regularised":
        lam = crossover * draw(_log_uniform(1e-4, 1e-1))
        weight, order = integral_weight(q, crossover, lam), q + 1
        text = f"integral_weight({q}, {crossover!r}, {lam!r})"
        corners.append(lam)
    else:
        order = draw(st.integers(1, 3))
        dc, hf = draw(_log_uniform(10.0, 1e4)), draw(_log_uniform(1e-3, 0.3))
        weight = makeweight(dc, crossover, hf, order=order)
        text = f"makeweight({dc!r}, {crossover!r}, {hf!r}, order={order})"
    while order < 3 and draw(st.booleans()):
        if order <= 1 and draw(st.booleans()):
            wz, wp = crossover * draw(_log_uniform(1e-2, 1e2)), crossover * draw(_log_uniform(1e-2, 1e2))
            zz, zp = draw(st.sampled_from([0.05, 0.2, 0.5, 0.9])), draw(st.sampled_from([0.1, 0.4, 0.7]))
            weight = weight * _second_order((wz, zz), (wp, zp))
            text += f" * second_order(({wz!r}, {zz}), ({wp!r}, {zp}))"
            corners += [wz, wp]
            order += 2
        else:
            wz, wp = crossover * draw(_log_uniform(1e-2, 1e2)), crossover * draw(_log_uniform(1e-2, 1e2))
            weight = weight * _first_order(wz, wp)
            text += f" * first_order({wz!r}, {wp!r})"
            corners += [wz, wp]
            order += 1
    return weight, text, corners, order


@st.composite
def robustness_weights(draw, relative_degree: int, base: float, dc_range=(1e-4, 1e-1)):
    """(W_TD, text, corners): stable, order 1-3, |W_TD(0)| in ``dc_range``, above 1 at high frequency.

    Either improper by e in 1..min(k, 2) (it grows like s^e), or proper with
    |W_TD(j inf)| in [2, 100]: the optimum gamma of (29) is then bounded (a weight
    below 1 everywhere lets the bandwidth of Q, and gamma, grow without limit).
    """
    dc = draw(_log_uniform(*dc_range))
    crossing = base * draw(_log_uniform(1e-1, 1e3))
    if draw(st.integers(0, 3)) == 0:
        order = draw(st.integers(1, 3))
        hf = draw(_log_uniform(2.0, 1e2))
        weight = makeweight(dc, crossing, hf, order=order)
        return weight, f"makeweight({dc!r}, {crossing!r}, {hf!r}, order={order})", [crossing]
    excess = draw(st.integers(0, min(relative_degree, 2)))
    poles = draw(st.integers(max(0, 1 - excess), 3 - excess))
    if excess == 0:
        poles = max(poles, 1)
    zeros = poles + excess
    corners: list[float] = []
    weight = control.tf([dc], [1.0])
    text = f"{dc!r}"
    # zeros first (low), then poles (high): a high-pass bound that rises from dc
    zero_product = 1.0
    remaining = zeros
    while remaining:
        wz = crossing * draw(_log_uniform(1e-2, 1.0))
        if remaining >= 2 and draw(st.booleans()):
            zeta = draw(st.sampled_from([0.05, 0.3, 0.7]))
            weight = weight * _second_order((wz, zeta), None)
            text += f" * second_order(({wz!r}, {zeta}), None)"
            remaining -= 2
            zero_product *= wz**2
        else:
            weight = weight * control.tf([1.0 / wz, 1.0], [1.0])
            text += f" * (s/{wz!r} + 1)"
            remaining -= 1
            zero_product *= wz
        corners.append(wz)
    if excess == 0:
        # poles whose product gives |W_TD(j inf)| = dc prod(wp) / prod(wz) = hf
        hf = draw(_log_uniform(2.0, 1e2))
        mean = (hf * zero_product / dc) ** (1.0 / poles)
        spread = [draw(_log_uniform(0.1, 10.0)) for _ in range(poles - 1)]
        factors = spread + [1.0 / math.prod(spread)]
    else:
        mean = crossing * draw(_log_uniform(1.0, 1e3))
        factors = [draw(_log_uniform(0.3, 3.0)) for _ in range(poles)]
    remaining = poles
    while remaining:
        if remaining >= 2 and draw(st.booleans()):
            wp = mean * math.sqrt(factors[remaining - 1] * factors[remaining - 2])
            zeta = draw(st.sampled_from([0.2, 0.5, 0.8]))
            weight = weight * _second_order(None, (wp, zeta))
            text += f" / second_order(({wp!r}, {zeta}))"
            remaining -= 2
        else:
            wp = mean * factors[remaining - 1]
            weight = weight * control.tf([1.0], [1.0 / wp, 1.0])
            text += f" / (s/{wp!r} + 1)"
            remaining -= 1
        corners.append(wp)
    return weight, text, corners


@st.composite
def inner_loop_cases(draw, classical: bool = False, hinf: bool = False, max_order: int = MAX_ORDER,
                     dc_range=(1e-4, 1e-1)):
    """Admissible continuous problems (29) with a structure (see the module notes)."""
    structure = draw(structures(classical=classical, max_order=max_order))
    q, k = structure.internal_model_order, structure.relative_degree
    w_c, text_c, corners_c, _ = draw(performance_weights(q, hinf=hinf))
    w_td, text_td, corners_td = draw(robustness_weights(k, corners_c[0] / 10.0, dc_range))
    problem = InnerLoopProblem(w_c, w_td)
    return Case(problem, structure, f"W_C = {text_c}; W_TD = {text_td}",
                tuple(corners_c + corners_td))


@st.composite
def sampled_cases(draw, classical: bool = False, max_order: int = MAX_ORDER):
    """Admissible sampled problems: Tustin images of continuous weights below Nyquist / 5."""
    structure = draw(structures(classical=classical, max_order=max_order))
    q, k = structure.internal_model_order, structure.relative_degree
    w_c, text_c, corners_c, _ = draw(performance_weights(q))
    w_td, text_td, corners_td = draw(robustness_weights(k, corners_c[0] / 10.0))
    top = max(corners_c + corners_td)
    ts = math.pi / (top * draw(_log_uniform(5.0, 1e3)))
    if draw(st.integers(0, 3)) == 0 and text_c.startswith("integral_weight") and "*" not in text_c \
            and text_c.count(",") == 1:
        r = control.poles(w_c).size
        performance = discrete_integral_weight(r - 1, corners_c[0], ts)
        text_c = f"discrete_integral_weight({r - 1}, {corners_c[0]!r}, Ts)"
    else:
        performance = tustin_weight(w_c, ts)
        text_c = f"tustin({text_c})"
    # W_TD improper: Tustin needs a proper weight; roll it off two decades above the top
    excess = len(control.zeros(w_td)) - len(control.poles(w_td))
    if excess > 0:
        roll = 100.0 * top
        w_td = w_td * control.tf([1.0], [1.0 / roll, 1.0]) ** excess
        text_td += f" / (s/{roll!r} + 1)^{excess}"
    problem = SampledProblem(performance, tustin_weight(w_td, ts), ts)
    return Case(problem, structure, f"Ts = {ts!r}; W_C = {text_c}; W_TD = tustin({text_td})",
                tuple(corners_c + corners_td))


@st.composite
def infeasible_cases(draw, classical: bool = False, hinf: bool = False, sampled: bool = False):
    """Problems with |W_TD(0)| >= 1: no filter of any structure has ||W_TD Q||_inf < 1."""
    structure = draw(structures(classical=classical))
    q, k = structure.internal_model_order, structure.relative_degree
    w_c, text_c, corners_c, _ = draw(performance_weights(q, hinf=hinf))
    w_td, text_td, corners_td = draw(robustness_weights(k, corners_c[0] / 10.0))
    # |W_TD(0)| in [1.001, 10]: at exactly 1 the rounding of the scaled weight can
    # leave |W_TD(0)| = 1 - 1e-16 and a feasible (gamma ~ 1e-15) problem (found by
    # the thorough profile: level 1.0 drawn, a verified binomial design returned)
    level = draw(_log_uniform(1.001, 10.0))
    dc = abs(control.dcgain(w_td))
    if draw(st.booleans()):
        # a dip below 1 between the low-frequency plateau and the rise
        notch = corners_c[0] * draw(_log_uniform(1e-2, 1e1))
        w_td = w_td * _second_order((notch, 0.02), (notch, 0.7))
        text_td += f" * notch({notch!r})"
    w_td = w_td * (level / dc)
    text_td = f"{level / dc!r} * ({text_td})"
    if sampled:
        top = max(corners_c + corners_td)
        ts = math.pi / (top * draw(_log_uniform(5.0, 1e3)))
        excess = len(control.zeros(w_td)) - len(control.poles(w_td))
        if excess > 0:
            w_td = w_td * control.tf([1.0], [1.0 / (100.0 * top), 1.0]) ** excess
        problem = SampledProblem(tustin_weight(w_c, ts), tustin_weight(w_td, ts), ts)
        text = f"Ts = {ts!r}; W_C = tustin({text_c}); W_TD = tustin({text_td})"
    else:
        problem = InnerLoopProblem(w_c, w_td)
        text = f"W_C = {text_c}; W_TD = {text_td}"
    return Case(problem, structure, text, tuple(corners_c + corners_td))


def time_limits():
    """Time limits (s) for the bounded-run-time property."""
    return st.sampled_from([0.3, 1.0, 2.0])


@st.composite
def closed_loop_cases(draw, classical: bool = False, max_order: int = 6):
    """Admissible closed-loop problems (20): a motor-like plant with a lead controller.

    Pn = g / (s (s/p + 1)) (p in [1, 1e3] rad/s), C = kp (s/wz + 1) / (s/wp + 1) with a
    lead of a factor 3 around the loop crossover w_l in p [0.1, 10] (phase margin about
    50 degrees), W_T = makeweight(dc, w_t, hf) crossing 1 at w_t = w_l 10^[0.7, 2], and
    W_SD = integral_weight(q, w_s) with w_s = w_l 10^[-2, -0.5]; problems whose
    precondition ||W_T T0||_inf < 1 fails are discarded.
    """
    from qconvex import ClosedLoopProblem

    # k >= 2, the relative degree of Pn (Pn^-1 Q proper)
    structure = draw(structures(classical=classical, max_order=max_order, min_relative_degree=2))
    q = structure.internal_model_order
    s = control.tf("s")
    pole = draw(_log_uniform(1.0, 1e3))
    loop = pole * draw(_log_uniform(0.1, 10.0))
    plant = 1.0 / (s * (s / pole + 1))
    lead = (s / (loop / 3.0) + 1) / (s / (3.0 * loop) + 1)
    magnitude = abs(complex((plant * lead)(1j * loop)))
    controller = (1.0 / magnitude) * lead
    dc = draw(_log_uniform(1e-3, 1e-1))
    crossing = loop * draw(_log_uniform(10.0**0.7, 1e2))
    hf = draw(_log_uniform(2.0, 10.0))
    uncertainty = makeweight(dc, crossing, hf)
    sensitivity = integral_weight(q, loop * draw(_log_uniform(1e-2, 10.0**-0.5)))
    try:
        problem = ClosedLoopProblem(plant, controller, uncertainty, sensitivity)
    except ValueError:
        from hypothesis import assume

        assume(False)
    text = (f"Pn = 1/(s (s/{pole!r} + 1)); C = lead at {loop!r}; W_T = makeweight({dc!r}, "
            f"{crossing!r}, {hf!r}); W_SD = integral_weight({q}, ...)")
    return Case(problem, structure, text, (pole, loop, crossing))
