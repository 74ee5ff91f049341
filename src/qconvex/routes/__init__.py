"""Design routes: one small class per method, all behind :func:`qconvex.design`."""
