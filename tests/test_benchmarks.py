"""benchmarks/bench_jam.py end to end on the smallest cells, and the premise of its per-compression cost."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def bench_jam():
    sys.path.insert(0, str(BENCH))
    try:
        import bench_jam
        yield bench_jam
    finally:
        sys.path.remove(str(BENCH))


def test_bench_jam_runs_and_writes_nothing_with_no_write():
    """In a process of its own (the script sets thread counts in the environment before numpy and jax
    load, and a jax-md peer is compiled when jax is installed)."""
    import subprocess

    results = BENCH / "RESULTS.md"
    before = results.read_bytes()
    run = subprocess.run([sys.executable, str(BENCH / "bench_jam.py"), "--ns", "2", "--seeds", "1", "--no-write"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    out = run.stdout
    assert results.read_bytes() == before
    rows = [ln for ln in out.splitlines() if ln.startswith(("| pbc | 2 |", "| fxw | 2 |", "| flw | 2 |"))]
    assert len(rows) == 6                      # a row per boundary in each of the two tables
    assert "cores busy on average" in out


@pytest.mark.parametrize("bc", ["pbc", "fxw", "flw"])
def test_the_first_compressions_touch_nothing_so_their_time_is_a_fixed_cost(bench_jam, bc):
    """'us per compression' times the paper protocol's first DILUTE compressions from phi0 = 5e-4: for
    the seeds it uses they take no FIRE step (no disk touches a disk or a wall), and the disks have only
    been scaled: the same fractions of the box as at the start."""
    from enumjam.cell import random_cell
    from enumjam.protocols import PROTOCOLS, jam_cell

    used = 0
    for s in range(20):
        cell = random_cell(bc, 4, 1.4, s, PROTOCOLS["paper"])
        x0, box0 = cell.x.copy(), np.sqrt(cell.area())
        r = jam_cell(cell, max_compressions=bench_jam.DILUTE)
        if r.n_fire_steps:
            continue
        used += 1
        assert r.n_compressions == bench_jam.DILUTE and r.status == 2      # stopped by the count, not jammed
        frac = np.sqrt(r.cell.area()) / box0
        assert frac == pytest.approx((1 + 2e-3) ** (-bench_jam.DILUTE / 2), rel=1e-9)
        if bc == "pbc":
            np.testing.assert_allclose(r.cell.x, x0 * frac, rtol=1e-9, atol=1e-12)
    assert used >= 5
    assert np.isfinite(bench_jam.compression_cost(bc, 4))     # a difference of two timings: its sign is noise
