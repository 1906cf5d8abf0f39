"""Central finite differences, written once for the F = -grad U and H = -dF/dx tests."""
import numpy as np

H_FD = 1e-6


def gradient(f, x, h=H_FD):
    """d f / d x_i of a scalar function by central differences (one column per DOF)."""
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))])


def jacobian(f, x, h=H_FD):
    """J_ij = d f_i / d x_j of a vector function by central differences."""
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(len(x))]).T
