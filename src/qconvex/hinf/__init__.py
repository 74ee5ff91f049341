"""The paper's H-infinity Q-filter synthesis (Section 1), one module per idea.

* :mod:`~qconvex.hinf.pseudo_plant`: the pseudo plant P~ of (3)-(5);
* :mod:`~qconvex.hinf.generalized_plant`: the generalised plant of (6), Youla form;
* :mod:`~qconvex.hinf.riccati`: the Riccati test and the controller, descriptor form;
* :mod:`~qconvex.hinf.internal_model`: roots of Q and the approximation (10);
* :mod:`~qconvex.hinf.synthesis`: the bounded gamma search with verified candidates;
* :mod:`~qconvex.hinf.reduction`: reduction to the requested order, k and q exact;
* :mod:`~qconvex.hinf.limit`: :func:`hinf_limit`, the full-order optimum.

The route itself is :class:`qconvex.routes.hinf.HinfRoute` (``method="hinf"``).
"""

from .limit import HinfLimit, hinf_limit

__all__ = ["HinfLimit", "hinf_limit"]
