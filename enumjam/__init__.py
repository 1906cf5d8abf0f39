"""enumjam: exhaustive jamming of small bidisperse disk cells and tessellated granular metamaterials.

Reproduces and extends Zhang, Wang et al., "Designing the pressure-dependent shear modulus using
tessellated granular metamaterials". Units: energy eps_pp, length sigma_s (small diameter), stress
eps_pp / sigma_s^2.  Python API (docs/api.md): `load_catalog`, `jam`, `modulus`, `tessellate`.
"""

__version__ = "0.1.0"


def _source_tree_analytic():
    """`enumjam.analytic` is the top-level folder analytic/ (installed under the enumjam namespace by
    the package-dir mapping of pyproject.toml).  A source checkout put on PYTHONPATH has no such
    mapping: load the folder beside this package as `enumjam.analytic`."""
    import importlib.util
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    if (here / "analytic").is_dir() or importlib.util.find_spec(__name__ + ".analytic") is not None:
        return
    init = here.parent / "analytic" / "__init__.py"
    if not init.is_file():
        return
    spec = importlib.util.spec_from_file_location(__name__ + ".analytic", init,
                                                  submodule_search_locations=[str(init.parent)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)


_source_tree_analytic()

from .api import jam, load_catalog, modulus, tessellate  # noqa: E402,F401
from .cell import BOUNDARIES, Cell, random_cell  # noqa: E402,F401
