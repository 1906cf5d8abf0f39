"""Mechanics of cells and assemblies: modes and quartic modes, linear response and the stiffness
matrix, the quasistatic shear protocol, compression along the geometrical family, the non-affine
measure.  See docs/mechanics.md for the conventions."""
from .compression import (
    compress_series,
    fit_lambda,
    fit_sinusoid,
    modulus_study,
    pressure_grid,
    theta_grid,
)
from .elastic import (
    Elastic,
    G_theta,
    mechanics_cell,
    newton_polish,
    relax,
    rotate_C,
    strip_rattlers,
)
from .modes import quartic_analysis, vibrational_modes
from .shear import shear_modulus

__all__ = [
    "Elastic",
    "G_theta",
    "compress_series",
    "fit_lambda",
    "fit_sinusoid",
    "mechanics_cell",
    "modulus_study",
    "newton_polish",
    "pressure_grid",
    "quartic_analysis",
    "relax",
    "rotate_C",
    "shear_modulus",
    "strip_rattlers",
    "theta_grid",
    "vibrational_modes",
]
