"""Packaging: analytic/ installs as enumjam.analytic (never as a top-level `analytic`), the committed
catalogs ship as package data, and the quick start runs from the built wheel outside the repository."""
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed():
    tomllib = pytest.importorskip("tomllib")
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "enumjam").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    assert found <= listed, f"add to [tool.setuptools] packages: {sorted(found - listed)}"
    assert cfg["package-dir"] == {"enumjam.analytic": "analytic", "enumjam._catalogs": "catalog"}
    assert not any(p == "analytic" or p.startswith("analytic.") for p in listed)


def test_source_tree_on_pythonpath_imports_enumjam_analytic(tmp_path):
    code = ("import sys, enumjam, enumjam.analytic.maxwell as m; "
            "print(m.__file__); print('analytic' in sys.modules); print(len(enumjam.load_catalog('pbc', 4)))")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True, cwd=tmp_path,
                       env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    path, top_level, n = r.stdout.split()
    assert Path(path) == ROOT / "analytic" / "maxwell.py" and top_level == "False" and n == "3"


def test_wheel_ships_the_catalogs_and_runs_the_quick_start(tmp_path):
    pytest.importorskip("setuptools")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                        "-w", str(tmp_path / "dist"), str(ROOT)], check=False, capture_output=True, text=True,
                       timeout=600)
    if r.returncode != 0:
        pytest.fail(f"pip wheel failed: {r.stderr[-2000:]}")
    wheel = next((tmp_path / "dist").glob("enumjam-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "enumjam/analytic/maxwell.py" in names and not any(n.startswith("analytic/") for n in names)
    assert {f"enumjam/_catalogs/{bc}/N{n}.json" for bc in ("pbc", "fxw", "flw") for n in (2, 4)} <= set(names)
    assert not any(n.endswith(".log.jsonl") for n in names)
    assert any(n.endswith("licenses/LICENSE") for n in names)
    assert "enumjam/gallery_assets/gallery.js" in names
    meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith("METADATA"))).decode()
    assert "License" in meta and "enumjam developers" in meta
    # the unpacked wheel alone (the dependencies of this interpreter) from a directory outside the repo
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(site)
    code = "import enumjam; print(enumjam.__file__); print(len(enumjam.load_catalog('pbc', 4)))"
    r = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True, text=True,
                       cwd=tmp_path, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    where, n = r.stdout.split()
    assert Path(where).is_relative_to(site) and n == "3"


def test_catalog_command_works_from_any_directory(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "enumjam", "catalog"], check=False, capture_output=True, text=True,
                       cwd=tmp_path, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = [ln.split() for ln in r.stdout.splitlines()[2:]]
    committed = sorted(f"{p.parent.name}/{p.stem}" for p in (ROOT / "catalog").glob("*/N*.json")
                       if p.name.count(".") == 1)
    assert sorted(row[0] for row in rows) == committed
    r = subprocess.run([sys.executable, "-m", "enumjam", "catalog", "fxw/N4"], check=False, capture_output=True,
                       text=True, cwd=tmp_path, env=env, timeout=120)
    assert r.returncode == 0 and "fxw N=4" in r.stdout and "6 packings" in r.stdout
