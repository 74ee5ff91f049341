"""Certified magnitude inequalities on continuous frequency (for (23), (27) and fits).

The sufficient conditions of the paper's Section 2.3,

    (23)  |W_TD^-1(jw)| < E(w) = |W_T^-1(jw) (1 + L(jw))| - |L(jw)|,
    (27)  |W_SD(jw) / (1 + L(jw))| < |W_C(jw)|,

must hold for *every* w >= 0.  A check on a frequency grid can miss a violation
squeezed between two grid points (a lightly damped resonance), so this module proves
such inequalities on the whole axis, w = 0 and w -> infinity included.

Modules, one idea each:

* :mod:`.charts`: a factored magnitude in one chart variable and its enclosures;
* :mod:`.factored`: :class:`FactoredMagnitude`, |G(jw)| by poles and zeros;
* :mod:`.inequality`: :class:`MagnitudeInequality`, the normal form (*) below;
* :mod:`.certificate`: :func:`certify` and :class:`MagnitudeCertificate`.

The inequality
--------------
Every condition is brought to one normal form,

    margin(w) := (1 - sum_i |B_i(jw)|) / |A(jw)| - 1  >=  mu   for all w in [0, inf],   (*)

that is, (1 + mu) |A| + sum_i |B_i| <= 1, where A and B_i are rational functions known
by their poles and zeros (:class:`FactoredMagnitude`) and mu >= 0 is the required
margin.  With S0 = 1 / (1 + L) and T0 = L / (1 + L):

* (23) is A = W_T S0 / W_TD, B_1 = W_T T0, because E = (1 - |W_T T0|) / |W_T S0|, so
  margin(w) = E(w) |W_TD(jw)| - 1 (no cancellation at low frequency, where both
  terms of E grow like |L|);
* (27) is A = W_SD S0 / W_C without B: margin(w) = |W_C (1 + L) / W_SD| - 1;
* ||G||_inf < 1 / (1 + mu) is A = G.

Enclosures on an interval
-------------------------
Write |G(jw)| = K w^nu prod_i |w - c_i|^(s_i), with c_i = -j r_i for each root r_i
(zeros s_i = +1, poles s_i = -1) and nu the net number of exact roots at s = 0,
because |jw - r| = |w + j r|.  Over w in [w1, w2] each factor has a closed-form range:

    min |w - c| = sqrt(Im(c)^2 + dist(Re(c), [w1, w2])^2),   max |w - c| = max(|w1 - c|, |w2 - c|),

which bounds every |A| and |B_i| on the interval (the natural enclosure) and hence
margin(w) from below by monotonicity of (*) in each term.  This bound is only first
order in the interval width, so near the tightest frequency (where the margin has a
minimum) it is complemented by the *mean-value form*

    margin(w) >= margin(c) - sup_[w1, w2] |margin'| (w2 - w1) / 2,   c = (w1 + w2) / 2,
    margin' = -[sum_i |B_i| (log|B_i|)' + (1 - sum_i |B_i|) (log|A|)'] / |A|,

with d/dw log|w - c_i| = u / (u^2 + Im(c_i)^2), u = w - Re(c_i), enclosed in closed form
(its extrema are at the interval ends or at u = +-|Im(c_i)|).  Its overestimation is
second order in the width, so tight margins are proven with few intervals.  The
larger of the two lower bounds is used.

The whole axis
--------------
Frequencies up to a split frequency w_s (the geometric mean of the extreme corner
frequencies) are handled in the chart t = w, the rest in the chart t = 1/w, where

    |w - c| = |c| |t - 1/c| / t,   so |G| = K prod|c_i|^(s_i) t^(-nu - sum s_i) prod |t - 1/c_i|^(s_i)

has the same form.  Both charts cover a closed interval [0, t_max]: the limits
w -> 0 and w -> infinity are the points t = 0, where the enclosures remain valid (the
power t^nu of the exact roots at s = 0, or of the relative degree, is enclosed
exactly: integrators of L, zeros of W_T at s = 0 and the high-frequency roll-off are
handled analytically).  Intervals that are neither proven nor violated are bisected
(geometrically; [0, t] at t / 16) up to a depth, an interval budget and a time limit.

Rounding
--------
The enclosures are computed in floating point and inflated by a relative slack that
covers rounding (``rounding_slack``) plus ten times the measured discrepancy between
the factored form and the polynomial coefficients it came from (the roots are
computed numerically).  The certificate is therefore rigorous for the factored form
and, up to that measured discrepancy, for the coefficients.

References
----------
.. [1] R. E. Moore, R. B. Kearfott and M. J. Cloud, *Introduction to Interval
   Analysis*, SIAM, 2009, ch. 6 (mean-value form).
.. [2] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 2.3, (23) and (27).
"""

from .certificate import (
    DEFAULT_MAX_DEPTH,
    DEFAULT_MAX_INTERVALS,
    DEFAULT_TIME_LIMIT,
    ROUNDING_SLACK,
    CertificateStatus,
    MagnitudeCertificate,
    certify,
)
from .factored import FactoredMagnitude
from .inequality import MagnitudeInequality, norm_inequality, upper_bound_inequality

__all__ = [
    "FactoredMagnitude",
    "MagnitudeInequality",
    "MagnitudeCertificate",
    "CertificateStatus",
    "certify",
    "upper_bound_inequality",
    "norm_inequality",
    "DEFAULT_MAX_DEPTH",
    "DEFAULT_MAX_INTERVALS",
    "DEFAULT_TIME_LIMIT",
    "ROUNDING_SLACK",
]
