"""Six-hump camel back function: the paper's GA test problem (section 5).

f(x, y) = (4 - 2.1 x^2 + x^4/3) x^2 + x y + (-4 + 4 y^2) y^2 on x in [-3, 3],
y in [-2, 2]; two global minima f = -1.031628453 at (0.08984, -0.71266) and
(-0.08984, 0.71266).
"""
from __future__ import annotations

import numpy as np

BOUNDS = ((-3.0, 3.0), (-2.0, 2.0))
MINIMUM = -1.0316284534898774
MINIMISERS = ((0.0898420131, -0.7126564032), (-0.0898420131, 0.7126564032))
SUCCESS_TOL = 1e-3


def six_hump_camel(xy) -> np.ndarray:
    """Vectorised: (P, 2) -> (P,) (a single (2,) point gives a 0-d array)."""
    a = np.asarray(xy, dtype=float)
    x, y = a[..., 0], a[..., 1]
    x2, y2 = x * x, y * y
    return (4.0 - 2.1 * x2 + x2 * x2 / 3.0) * x2 + x * y + (-4.0 + 4.0 * y2) * y2
