"""Design routes: one small class per method, all behind :func:`qconvex.design`.

* :mod:`.base`: :class:`~qconvex.routes.base.Route` (settings as fields, capabilities
  as class attributes) and :class:`~qconvex.routes.base.RouteOutcome`;
* :mod:`.classical`: binomial, Butterworth and Bessel filters tuned by bandwidth;
* :mod:`.hinf`: the paper's H-infinity synthesis;
* :mod:`.convex_common`: the options and the record shared by the convex routes;
* :mod:`.pole_choice`: how the convex routes fix or search the poles;
* :mod:`.socp`: the gridded SOCP with its continuous-frequency certificate;
* :mod:`.lmi`: the grid-free bounded-real LMI.

The routes are listed by name in :data:`qconvex.pipeline.ROUTES`; verification is
not a route's job (:func:`qconvex.pipeline.run_route`, :func:`qconvex.design`).
"""
