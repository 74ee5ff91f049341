"""The convex routes of (29) with fixed poles: one module per idea.

* :mod:`.parametrization`: frequency-scaled, orthonormalised coordinates;
* :mod:`.frequency_data`: the affine maps of (29) on a grid;
* :mod:`.socp`: the peak-minimising cone program at fixed gamma (Clarabel);
* :mod:`.gamma_search`: the safeguarded root finder on t*(gamma);
* :mod:`.certificate`: grid refinement against the continuous evaluator;
* :mod:`.lmi`: the grid-free bounded-real (KYP) SDP;
* :mod:`.poles`: pole families, bandwidth search and convex-concave pole updates.
"""
