"""Progress output without a terminal, and the cold-cache test behind the compile notice."""
import io

from enumjam import progress as PR


def test_plain_progress_writes_a_line_every_five_per_cent():
    buf = io.StringIO()
    bar = PR.PlainProgress(500, desc="pbc N=4", unit="sample", file=buf)
    for _ in range(500):
        bar.update(1)
        bar.set_postfix(classes=3, refresh=False)        # tqdm's keyword, not a field
    bar.close()
    out = buf.getvalue()
    lines = out.splitlines()
    assert "\r" not in out
    assert len(lines) == 20                      # 5 %, 10 %, ..., 100 %: one line each, none repeated
    assert lines[-1].startswith("pbc N=4: 500/500 samples (100%)") and "classes=3" in lines[-1]
    assert "refresh" not in out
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


def test_compile_notice_is_one_line_at_the_first_compilation_only():
    """A cache miss triggers the notice once; calling the compiled kernel again, or compiling a
    second kernel, prints nothing more; an installed listener is silent while nothing compiles."""
    from numba import njit

    buf = io.StringIO()
    PR.remove_compile_notice()           # a CLI call earlier in this process may have installed (and used) it
    PR.compile_notice(file=buf)
    try:
        assert buf.getvalue() == ""

        @njit
        def f(x):
            return 2.0 * x

        assert f(1.5) == 3.0
        assert buf.getvalue() == PR.NOTICE + "\n"
        f(2.5)

        @njit
        def g(x):
            return x + 1.0

        g(1.0)
        assert buf.getvalue() == PR.NOTICE + "\n"
    finally:
        PR.remove_compile_notice()


def test_compile_notice_silent_for_cached_kernels():
    """Kernels already loaded (or loaded from the disk cache) fire no compile event."""
    import numpy as np

    from enumjam.potentials import pairs
    x, r, cs = np.array([0.0, 0.0, 1.0, 0.0]), np.array([0.5, 0.5]), np.array([0, 2])
    pairs.pp_list_cells(x, r, cs, 0.0)                # compiled or loaded before the listener exists
    buf = io.StringIO()
    PR.compile_notice(file=buf)
    try:
        pairs.pp_list_cells(x, r, cs, 0.0)
        assert buf.getvalue() == ""
    finally:
        PR.remove_compile_notice()
