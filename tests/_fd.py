"""Central finite differences, written once for every F = -grad U, H = -dF/dx and stress test
(also served by the `numdiff` fixture of tests/conftest.py)."""
import numpy as np

H_FD = 1e-6


def central_gradient(f, x, h: float = H_FD):
    """d f / d x_i by central differences (f(x + h e_i) - f(x - h e_i)) / (2 h); f may return an
    array, then the result is the Jacobian with one column per x_i.  Error O(h^2 f''')."""
    x = np.asarray(x, dtype=float)
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e.flat[i] = h
        cols.append((np.asarray(f(x + e)) - np.asarray(f(x - e))) / (2 * h))
    return np.stack(cols, axis=-1)


def central_second(f, x, h: float):
    """d2 f / d x^2 of a scalar function of one variable by (f(x + h) - 2 f(x) + f(x - h)) / h^2."""
    return (f(x + h) - 2 * f(x) + f(x - h)) / h ** 2


def gradient(f, x, h=H_FD):
    """d f / d x_i of a scalar function (one entry per DOF)."""
    return central_gradient(f, x, h)


def jacobian(f, x, h=H_FD):
    """J_ij = d f_i / d x_j of a vector function."""
    return central_gradient(f, x, h)
