"""The convex routes of (29) with fixed poles: one module per idea.

* :mod:`.parametrization`: frequency-scaled, orthonormalised coordinates;
* :mod:`.frequency_data`: the affine maps of (29) on a grid;
* :mod:`.socp`: the peak-minimising cone program at fixed gamma (Clarabel);
* :mod:`.gamma_search`: the safeguarded root finder on t*(gamma);
* :mod:`.direct`: the fixed-pole optimum as one cone program (minimise 1/gamma^2), the
  gamma search as its fallback;
* :mod:`.certificate`: grid refinement against the continuous evaluator;
* :mod:`.lmi`: the grid-free bounded-real (KYP) SDP;
* :mod:`.poles`: pole families, bandwidth and scale searches, convex-concave pole updates;
* :mod:`.hinf_poles`: the poles of the full-order H-infinity Q, without artefacts;
* :mod:`.pole_parameters`: the pole search's variables (quadratic factors, log-coefficients);
* :mod:`.pole_gradient`: rows linearised in the poles, dual gradient of gamma*;
* :mod:`.pole_search`: the trust-region pole search (the default);
* :mod:`.starts`: given starts of the pole search (pole sets, filters, lower orders embedded).

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", problem (29).
.. [2] S. Boyd and L. Vandenberghe, *Convex Optimization*, Cambridge University
   Press, 2004, section 4.4.2 (second-order cone programs).
.. [3] P. Gahinet and P. Apkarian, "A linear matrix inequality approach to
   H-infinity control", International Journal of Robust and Nonlinear Control 4
   (1994) 421-448.
"""
