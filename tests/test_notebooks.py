"""Execute every notebook under notebooks/ with nbclient (a notebook that breaks fails the suite)."""
from __future__ import annotations

import glob
import os
import sys

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NOTEBOOKS = sorted(glob.glob(os.path.join(ROOT, "notebooks", "*.ipynb")))
TIMEOUT = 120   # seconds per cell


def _kernel_name() -> str:
    """'python3' when that kernelspec exists, else a kernelspec for the running interpreter."""
    try:
        from jupyter_client.kernelspec import KernelSpecManager
        if "python3" in KernelSpecManager().find_kernel_specs():
            return "python3"
    except Exception:
        pass
    from ipykernel.kernelspec import install
    install(user=True, kernel_name="enumjam-test", display_name=f"Python ({sys.executable})")
    return "enumjam-test"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[os.path.basename(p) for p in NOTEBOOKS])
def test_notebook_executes(path):
    nb = nbformat.read(path, as_version=4)
    # stored outputs: the notebook is committed executed
    assert any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), "notebook stored without outputs"
    client = nbclient.NotebookClient(nb, timeout=TIMEOUT, kernel_name=_kernel_name(),
                                     resources={"metadata": {"path": ROOT}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors
