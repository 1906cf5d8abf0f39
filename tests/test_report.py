"""enumjam.report rewrites only its own section of a results file; enumjam.fourier recovers a known
series and agrees with the paper's three-term fit (enumjam.mechanics.compression.fit_sinusoid)."""
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from enumjam.fourier import design, fourier_fit
from enumjam.mechanics.compression import fit_sinusoid
from enumjam.report import CpuShare, num, table, write_section


def test_write_section_replaces_its_block_and_keeps_the_rest(tmp_path):
    path = tmp_path / "RESULTS.md"
    write_section(path, "a", "first a")
    write_section(path, "b", "only b")
    path.write_text(path.read_text() + "\nhand-written note\n")
    write_section(path, "a", "second a")
    text = path.read_text()
    assert "second a" in text and "first a" not in text
    assert text.count("<!-- a -->") == 1 and "only b" in text and "hand-written note" in text
    assert text.index("<!-- a -->") < text.index("<!-- b -->")        # replaced in place, not appended
    assert not list(tmp_path.glob("*.tmp"))


def test_table_and_num():
    assert table(["x", "y"], [[1, "a"]]).splitlines() == ["| x | y |", "|---|---|", "| 1 | a |"]
    assert (num(None), num(float("nan")), num(0.000123456)) == ("-", "nan", "0.000123")


@pytest.mark.skipif(not os.path.exists("/proc/stat"), reason="CpuShare reads /proc/stat (Linux)")
def test_cpu_share_counts_a_busy_neighbour_and_not_itself():
    """Two independent clocks agree: the CPU seconds a busy child process reports for itself
    (resource usage of the reaped child) are found among the machine's busy seconds that are not this
    process's own (/proc/stat minus os.times), and this process's own busy loop is counted as own."""
    code = "import time\nt = time.process_time()\nwhile time.process_time() - t < 0.6: pass"
    with CpuShare() as share:
        t0 = os.times()
        subprocess.run([sys.executable, "-c", code], check=True)
        t1 = os.times()
        x, t = 0.0, time.process_time()
        while time.process_time() - t < 0.3:                      # own work
            x += 1.0
    child = (t1.children_user + t1.children_system) - (t0.children_user + t0.children_system)
    assert child > 0.55
    # /proc/stat ticks at 1/CLK_TCK (10 ms): the child's seconds are in others, within a few ticks
    assert share.others > child - 0.1
    # ... and no more than the cores could have given besides this process (the bound fails if own time
    # were not subtracted only where the machine is idle; a wrong clock rate fails it anywhere)
    assert share.others <= (os.cpu_count() or 1) * share.wall - share.own + 0.1
    assert share.own > 0.25
    assert share.wall >= share.own
    assert "cores busy on average" in share.line()


def test_fourier_fit_recovers_a_period_pi_series():
    th = np.arange(24) * np.pi / 48                                   # the paper's range [0, pi/2)
    c_true = np.array([0.3, -0.05, 0.02, 0.1, -0.07])                 # 1, cos 2t, sin 2t, cos 4t, sin 4t
    y = design(th) @ c_true
    c, fitted, r2 = fourier_fit(th, y)
    assert np.allclose(c, c_true, atol=1e-12) and np.allclose(fitted, y, atol=1e-12) and r2 == pytest.approx(1.0)
    noisy = y + 1e-2 * np.random.default_rng(0).normal(size=len(th))
    assert fourier_fit(th, noisy)[2] < 1.0


def test_fourier_fit_of_order_4_is_the_papers_sinusoid():
    th = np.arange(16) * np.pi / 32
    rng = np.random.default_rng(1)
    lam = 0.2 + 0.1 * np.sin(4 * (th - 0.3)) + 0.01 * np.cos(2 * th) + 1e-3 * rng.normal(size=len(th))
    c, _, r2 = fourier_fit(th, lam, orders=(4,))                      # 1, cos 4t, sin 4t
    la, th0, ldc, r2s = fit_sinusoid(th, lam)
    assert ldc == pytest.approx(c[0], abs=1e-12) and la == pytest.approx(np.hypot(c[1], c[2]), abs=1e-12)
    assert np.allclose(la * np.sin(4 * (th - th0)) + ldc, design(th, (4,)) @ c, atol=1e-12)
    assert r2 == pytest.approx(r2s, abs=1e-12)
