"""Progress output without a terminal, and the cold-cache test behind the compile notice."""
import io
import shutil

from enumjam import progress as PR


def test_plain_progress_writes_a_line_every_five_per_cent():
    buf = io.StringIO()
    bar = PR.PlainProgress(500, desc="pbc N=4", unit="sample", file=buf)
    for _ in range(500):
        bar.update(1)
        bar.set_postfix(classes=3)
    bar.close()
    out = buf.getvalue()
    lines = out.splitlines()
    assert "\r" not in out
    assert len(lines) == 20                      # 5 %, 10 %, ..., 100 %: one line each, none repeated
    assert lines[-1].startswith("pbc N=4: 500/500 samples (100%)") and "classes=3" in lines[-1]
    assert len(out) < 2000


def test_resumed_and_interrupted_runs_report_where_they_are():
    buf = io.StringIO()
    bar = PR.PlainProgress(100, initial=40, desc="x", file=buf)
    for _ in range(7):
        bar.update(1)
    bar.close()
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith("x: 45/100") and lines[-1].startswith("x: 47/100")


def test_progress_bar_is_plain_when_stderr_is_not_a_terminal(capsys):
    assert isinstance(PR.progress_bar(10), PR.PlainProgress)


def test_kernels_cold_follows_the_numba_cache(tmp_path):
    # a copy of the jitted modules with the current cache indexes: warm once the real package ran
    import numpy as np

    from enumjam.potentials import pairs
    pairs.pp_list_cells(np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.5, 0.5]), np.array([0, 2]), 0.0)  # cached

    pkg = tmp_path / "pkg"
    (pkg / "potentials" / "__pycache__").mkdir(parents=True)
    src = PR._PKG / "potentials"
    shutil.copy(src / "pairs.py", pkg / "potentials" / "pairs.py")
    for f in (src / "__pycache__").glob("pairs.*.nbi"):
        shutil.copy(f, pkg / "potentials" / "__pycache__" / f.name)
    mods = ("potentials/pairs.py",)
    assert not PR.kernels_cold(pkg, mods)
    with open(pkg / "potentials" / "pairs.py", "a") as fh:   # an edited source: Numba recompiles
        fh.write("\n# edited\n")
    assert PR.kernels_cold(pkg, mods)
    shutil.copy(src / "pairs.py", pkg / "potentials" / "pairs.py")
    assert not PR.kernels_cold(pkg, mods)
    shutil.rmtree(pkg / "potentials" / "__pycache__")          # no cache at all
    assert PR.kernels_cold(pkg, mods)


def test_kernels_cold_reads_numba_cache_dir(tmp_path, monkeypatch):
    import hashlib
    import os

    import numpy as np

    from enumjam.potentials import pairs
    pairs.pp_list_cells(np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.5, 0.5]), np.array([0, 2]), 0.0)  # cached
    pkg = tmp_path / "pkg"
    (pkg / "potentials").mkdir(parents=True)
    shutil.copy(PR._PKG / "potentials" / "pairs.py", pkg / "potentials" / "pairs.py")
    mods = ("potentials/pairs.py",)
    cache = tmp_path / "numba-cache"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    assert PR.kernels_cold(pkg, mods)
    folder = os.path.abspath(pkg / "potentials")
    mirror = cache / f"potentials_{hashlib.sha1(folder.encode()).hexdigest()}"
    mirror.mkdir(parents=True)
    for f in (PR._PKG / "potentials" / "__pycache__").glob("pairs.*.nbi"):
        shutil.copy(f, mirror / f.name)
    assert not PR.kernels_cold(pkg, mods)
