"""enumjam: exhaustive jamming of small bidisperse disk cells and tessellated granular metamaterials.

Reproduces and extends Zhang, Wang et al., "Designing the pressure-dependent shear modulus using
tessellated granular metamaterials". Units: energy eps_pp, length sigma_s (small diameter), stress
eps_pp / sigma_s^2.
"""

__version__ = "0.1.0"

from .cell import Cell, BOUNDARIES, random_cell  # noqa: E402,F401
from .protocols import jam  # noqa: E402,F401
