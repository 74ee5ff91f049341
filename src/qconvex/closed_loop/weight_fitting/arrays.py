"""Array types of the weight fits."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["FloatArray", "ComplexArray"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
