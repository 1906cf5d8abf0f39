"""Mechanics of single cells (issue 4): modes and quartic modes, linear response and the stiffness
matrix, the quasistatic shear protocol, compression along the geometrical family.  See
docs/mechanics.md for the conventions."""
from .compression import (compress_series, fit_lambda, fit_sinusoid, modulus_study,  # noqa: F401
                          pressure_grid, theta_grid)
from .elastic import (Elastic, G_theta, mechanics_cell, newton_polish, relax,  # noqa: F401
                      rotate_C, strip_rattlers)
from .modes import quartic_analysis, vibrational_modes  # noqa: F401
from .shear import shear_modulus  # noqa: F401
