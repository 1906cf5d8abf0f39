"""Cell drawings: every contact segment read back from the matplotlib artists has the contact's length
and ends on the centre of the disk (or periodic image) it touches, or on the wall it touches."""
import os

import numpy as np
import pytest

from enumjam.catalog import entry_cell, load
from enumjam.contacts import analyze
from enumjam.plot import CONTACT_GID, draw_cell, plt, save_cell_plot

CASES = [("pbc", 4), ("pbc", 6), ("pbc", 8), ("fxw", 4), ("flw", 6)]


def _cell(bc, n, which=0):
    cat = load(f"catalog/{bc}/N{n}.json")
    return entry_cell(cat, cat["packings"][which]["id"])


def _drawn_segments(ax):
    out = []
    for ln in ax.lines:
        if ln.get_gid() == CONTACT_GID:
            x, y = ln.get_xdata(), ln.get_ydata()
            out.append((np.array([x[0], y[0]]), np.array([x[1], y[1]])))
    return out


def _on_lattice_image(p, centre, lattice):
    """p = centre + integer combination of the lattice vectors?"""
    m = np.linalg.solve(lattice, p - centre)
    return np.allclose(m, np.round(m), atol=1e-9)


@pytest.mark.parametrize("bc,n", CASES)
def test_every_contact_segment_has_the_contact_length(bc, n):
    cell = _cell(bc, n)
    net = analyze(cell)
    fig, ax = plt.subplots()
    draw_cell(ax, cell, net)
    segs = _drawn_segments(ax)
    plt.close(fig)
    # lengths the contact network holds: sigma_jk (1 - overlap) for pp, R_j (1 - overlap) for pb
    want = sorted([(cell.radii[j] + cell.radii[k]) * (1 - ov) for j, k, _, _, ov in net.pp]
                  + [cell.radii[j] * (1 - ov) for j, _, _, ov in net.pb])
    got = [float(np.linalg.norm(b - a)) for a, b in segs]
    assert len(segs) >= net.n_contacts > 0
    for g in got:   # each drawn segment is one of the contacts (periodic ones may be drawn at both ends)
        assert min(abs(g - w) for w in want) < 1e-9, (g, want)
    assert max(got) < 2 * cell.radii.max()      # never a line across the box
    if cell.periodic:    # both ends sit on disk centres or their periodic images
        for a, b in segs:
            for end in (a, b):
                assert any(_on_lattice_image(end, c, cell.lattice) for c in cell.pos)
    else:                # pp ends on disk centres; pb ends on a wall segment
        walls = [(cell.verts[cell.cell_verts[0, i]], cell.verts[cell.cell_verts[0, (i + 1) % 4]]) for i in range(4)]
        for a, b in segs:
            assert any(np.allclose(a, c) for c in cell.pos)
            on_disk = any(np.allclose(b, c) for c in cell.pos)
            on_wall = any(abs((w1 - w0)[0] * (b - w0)[1] - (w1 - w0)[1] * (b - w0)[0]) < 1e-9 * np.linalg.norm(w1 - w0)
                          for w0, w1 in walls)
            assert on_disk or on_wall


def test_saved_plot_has_title_and_legend(tmp_path):
    cell = _cell("pbc", 6)
    net = analyze(cell)
    out = tmp_path / "cell.png"
    captured = {}
    orig = plt.Figure.savefig

    def spy(fig, *a, **k):
        captured["title"] = fig.axes[0].get_title()
        captured["legend"] = [t.get_text() for lg in fig.legends for t in lg.get_texts()]
        return orig(fig, *a, **k)

    plt.Figure.savefig = spy
    try:
        save_cell_plot(cell, net, out, title="pbc N=6")
    finally:
        plt.Figure.savefig = orig
    assert out.stat().st_size > 1000
    assert "phi" in captured["title"] and f"$N_c$ = {net.n_contacts}" in captured["title"]
    assert net.stability in captured["title"]
    assert "contact" in captured["legend"] and "periodic box" in captured["legend"]


def test_save_figure_replaces_in_one_step_and_says_so(tmp_path, capsys):
    """A figure is written to a temporary file and renamed: a failed write leaves the earlier image as
    it was and no partial file; a replaced image is named on stderr."""
    from enumjam.plot import save_figure

    out = tmp_path / "fig.png"
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    save_figure(fig, out)
    first = out.read_bytes()
    assert first[:8] == b"\x89PNG\r\n\x1a\n" and capsys.readouterr().err == ""
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask          # a new file's mode, not the temporary's
    fig, ax = plt.subplots()
    with pytest.raises(TypeError):
        save_figure(fig, out, no_such_keyword=1)
    assert out.read_bytes() == first and sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]
    fig, ax = plt.subplots()
    ax.plot([0, 1], [1, 0])
    os.chmod(out, 0o640)
    save_figure(fig, out, dpi=50)
    assert out.read_bytes() != first and f"replaced the existing {out}" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png"]
    assert out.stat().st_mode & 0o777 == 0o640                    # the replaced file's mode is kept
    fig, ax = plt.subplots()
    save_figure(fig, tmp_path / "noext")                           # savefig's rule: its format's extension
    assert (tmp_path / "noext.png").read_bytes()[:4] == b"\x89PNG"
