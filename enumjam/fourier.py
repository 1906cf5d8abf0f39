"""Least-squares Fourier series in the shear angle theta, to period pi.

    y(theta) ~ c_0 + sum_{k in orders} (a_k cos(k theta) + b_k sin(k theta))

With the default orders (2, 4), the five terms 1, cos 2t, sin 2t, cos 4t, sin 4t describe any
G(theta) or lambda(theta) of a 2-D elastic response: the rotated stiffness tensor gives the period
pi/2 terms (4t), and the prestress term of the rotated stress (docs/model.md, readings) the period pi
terms (2t).  `enumjam.mechanics.compression.fit_sinusoid` is the three-term (1, sin 4t, cos 4t)
special case the paper writes down (Zhang et al., Phys. Rev. E 108, 034901 (2023), Sec. III B).
"""
from __future__ import annotations

import numpy as np


def design(theta, orders=(2, 4)) -> np.ndarray:
    """Columns 1, cos(k t), sin(k t) for k in orders, at the angles ``theta``."""
    t = np.asarray(theta, dtype=float)
    cols = [np.ones_like(t)]
    for k in orders:
        cols += [np.cos(k * t), np.sin(k * t)]
    return np.stack(cols, axis=1)


def fourier_fit(theta, y, orders=(2, 4)):
    """Coefficients (c_0, a_k1, b_k1, a_k2, b_k2, ...) of the least-squares series, the fitted values
    at ``theta``, and R^2 (1 when y is constant)."""
    y = np.asarray(y, dtype=float)
    A = design(theta, orders)
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    fitted = A @ c
    tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum((y - fitted) ** 2)) / tot if tot > 0 else 1.0
    return c, fitted, r2
