"""Tessellated granular metamaterials: n_rows x n_cols flexible-walled cells sharing walls
(docs/model.md protocol 4, docs/tessellation.md).

Construction (`construct`: grid copies, snapping, rest lengths, release, the re-jam to onset) and
numbering (`grid`) are particular to assemblies; their mechanics is the one stack of
`enumjam.mechanics`, which takes an assembly as it takes a single cell (`sweep` records G(theta, p)
along the compression).  `compat` keeps the former entry points as adapters over that stack.
"""
from ..mechanics.compression import parse_pressures, pressure_grid, theta_grid
from ..mechanics.nonaffine import cell_vertex_offsets, falk_langer, nonaffine
from .compat import LinearResponse, linear_response, nonaffine_linear, shear_protocol
from .construct import P_JAM, Assembly, assembly_fire, bring_to_pressure, build
from .grid import (
    boundary_vertices,
    grid_id,
    parse_release,
    position_types,
    side_midpoints,
)
from .sweep import (
    changed_cells,
    contact_sets,
    hypostatic_packing,
    modulus_sweep,
    single_cell_sweep,
    stress_report,
)

__all__ = ["P_JAM", "Assembly", "LinearResponse", "assembly_fire", "boundary_vertices", "bring_to_pressure",
           "build", "cell_vertex_offsets", "changed_cells", "contact_sets", "falk_langer", "grid_id",
           "hypostatic_packing", "linear_response", "modulus_sweep", "nonaffine", "nonaffine_linear",
           "parse_pressures", "parse_release", "position_types", "pressure_grid", "shear_protocol",
           "side_midpoints", "single_cell_sweep", "stress_report", "theta_grid"]
