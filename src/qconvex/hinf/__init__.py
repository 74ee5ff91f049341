"""The paper's H-infinity Q-filter synthesis (Section 1), one module per idea.

* :mod:`~qconvex.hinf.pseudo_plant`: the pseudo plant P~ of (3)-(5);
* :mod:`~qconvex.hinf.generalized_plant`: the generalised plant of (6), Youla form;
* :mod:`~qconvex.hinf.riccati`: the Riccati test and the controller, descriptor form;
* :mod:`~qconvex.hinf.internal_model`: roots of Q and the approximation (10);
* :mod:`~qconvex.hinf.synthesis`: the bounded gamma search with verified candidates;
* :mod:`~qconvex.hinf.reduction`: reduction to the requested order, k and q exact.

The route itself is :class:`qconvex.routes.hinf.HinfRoute` (``method="hinf"``), and
the full-order optimum :func:`qconvex.hinf_limit` (:mod:`qconvex.physical_limit`)
runs it through :func:`qconvex.design`; this package imports neither.

References
----------
.. [1] R. J. Song and Y. J. Nam, "Design Method of Disturbance Observer Guaranteeing
   Closed Robust Stability", Section 1.
.. [2] K. Glover and J. C. Doyle, "State-space formulae for all stabilizing
   controllers that satisfy an H-infinity-norm bound and relations to risk
   sensitivity", Systems & Control Letters 11 (1988) 167-172.
.. [3] K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*, Prentice
   Hall, 1996.
"""
