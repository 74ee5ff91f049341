"""Weights W_TD and W_C that satisfy (23) and (27) strictly, certified on continuous frequency.

The paper (Section 2.3) replaces the closed-loop problem (20) by the inner-loop
problem (29) through two weights that must satisfy, strictly and for every w,

    (23)  |W_TD^-1(jw)| < E(w) := |W_T^-1(jw) (1 + L(jw))| - |L(jw)|,    L = Pn C,
    (27)  |W_SD(jw) / (1 + L(jw))| < |W_C(jw)|.

E(w) > 0 for all w requires ||W_T T0||_inf < 1 with T0 = L / (1 + L).  With
S0 = 1 / (1 + L), E = (1 - |W_T T0|) / |W_T S0|, which is how it is evaluated here (no
cancellation at low frequency, where both terms of E grow like |L|).

The package gives

* :func:`bound_data`: 1/E(w) and |W_SD S0| on a grid, the frequency data the gridded
  methods use directly (with :meth:`BoundData.robustness_weight` and
  :meth:`BoundData.performance_weight` as frequency-data weights);
* :func:`robustness_weight_from_bound` and :func:`performance_weight_from_sensitivity`:
  stable, minimum-phase rational weights of a chosen order for the H-infinity method,
  fitted to bound the targets m = (1 + margin)/E and |W_SD S0| (1 + margin) from above as
  tightly as possible, and *certified* on continuous frequency against the true E(w)
  and |W_SD S0| by :mod:`qconvex.magnitude_bounds` (a fit that violates the bound
  between grid points is refined or raised, never returned);
* :func:`fit_upper_bound`: the same fit for plain magnitude data (checked on the grid);
* :func:`certify_robustness_weight`, :func:`certify_performance_weight`: certificates of
  (23) and (27) for any given weights (e.g. hand-fitted ones).

The fit
-------
W(s) = g s^(-r) prod_i Z_i(s) / prod_j P_j(s), with r exact integrators (kept from W_SD
for W_C; none for W_TD) and factors normalised to 1 at s = 0:
quadratics s^2/w^2 + 2 zeta s/w + 1 and, for an odd degree, one s/w + 1.  The parameters
(log w, log zeta) make every factor stable and minimum phase by construction (zeta > 0
covers complex and real pairs).  With d_k = log|W(jw_k)| - log m(w_k), the fit solves

    minimise  sum_k c_k d_k   subject to   d_k >= 0 on the grid,

c_k the trapezoid weights of the grid in log w (the integral of log(|W|/m) over log
frequency).  With a floor f > 0, d_k in the objective is replaced by
log(|W_k|^2 + f^2)/2 - log(m_k^2 + f^2)/2, so that decades where both |W| and m are
far below f (for W_TD: below the loop's crossover, where |W_TD Q| < 1 is slack for any
fit) do not dominate the integral; the constraints d_k >= 0 are unchanged.  The
problem is solved by SLSQP with analytic gradients, started from several points: a chain
that raises the order one step at a time from the best constant weight (inserting a
cancelling pole-zero pair, so each order starts as good as the previous one), a
model-based start (balanced truncation of the loop function that dominates the
target: W_T S0 for (23), the non-integral part of W_SD S0 for (27)), each with and
without a preliminary least-squares fit of log|W| to log m.  The best is certified on
continuous frequency; if the certificate finds a violation between grid points, its
frequency is added to the grid and the fit is repeated (``max_refinements``), and as a
last resort the gain is raised by exactly the missing factor (``max_gain_raises``),
then certified again.

Modules, one idea each:

* :mod:`.inequalities`: the outer loop for the fits, (23) and (27) in normal form,
  their certificates;
* :mod:`.bound_data`: the bounds as frequency data;
* :mod:`.shape`: the parametrised weight and its closed-form Jacobian;
* :mod:`.fit`: the fit, the certificate-driven repair and the plain data fit;
* :mod:`.fitted`: :class:`FittedWeight` and its :class:`Tightness`;
* :mod:`.loop_weights`: W_TD and W_C from Pn, C, W_T and W_SD.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.3, equations (21)-(28).
"""

from .bound_data import BoundData, bound_data
from .fit import (
    DEFAULT_DECADES,
    DEFAULT_MAX_GAIN_RAISES,
    DEFAULT_MAX_REFINEMENTS,
    DEFAULT_POINTS,
    DEFAULT_TIME_LIMIT,
    fit_upper_bound,
)
from .fitted import FittedWeight, Tightness, tightness
from .inequalities import (
    DEFAULT_MARGIN,
    certify_performance_weight,
    certify_robustness_weight,
    performance_inequality,
    robustness_inequality,
)
from .loop_weights import ROBUSTNESS_FLOOR, performance_weight_from_sensitivity, robustness_weight_from_bound

__all__ = [
    "BoundData",
    "Tightness",
    "FittedWeight",
    "tightness",
    "bound_data",
    "robustness_inequality",
    "performance_inequality",
    "certify_robustness_weight",
    "certify_performance_weight",
    "fit_upper_bound",
    "robustness_weight_from_bound",
    "performance_weight_from_sensitivity",
    "DEFAULT_MARGIN",
    "ROBUSTNESS_FLOOR",
    "DEFAULT_POINTS",
    "DEFAULT_DECADES",
    "DEFAULT_MAX_REFINEMENTS",
    "DEFAULT_MAX_GAIN_RAISES",
    "DEFAULT_TIME_LIMIT",
]
