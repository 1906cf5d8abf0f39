"""A static HTML gallery of the catalogs: one page per (boundary, N) and an index.

Every packing is drawn as inline SVG (disks shaded by size, rattlers grey, contacts red, walls black,
the periodic box dashed with its faded images; the same contact geometry as `enumjam.plot`), with
phi_J, N_c / N_d, N_r, stability, count and, when the mechanics companion of the catalog (`enumjam
analyze`, `find_mechanics`) is found, G0(theta) and lambda(theta) = dG/dp.  Sorting and filtering are plain
JavaScript inlined into each page (no server, no network: the pages work from file://).

N = 4 pages follow the paper's figure of the N = 4 cells: one strip of configurations numbered 1..k
in the paper's order (fewest rattlers first, then fewest contacts), and for walled cells a shared
background colour marks a contact network that the other walled boundary (fxw <-> flw) also has.
"""
from __future__ import annotations

import html
import json
import time
from pathlib import Path

import numpy as np

from .plot import CONTACT, LARGE, RATTLER, SMALL, contact_segments, wrap_periodic

ASSETS = Path(__file__).resolve().parent / "gallery_assets"
BC_NAMES = {"pbc": "periodic boundaries (PBC)", "fxw": "fixed walls (FXW)", "flw": "flexible walls (FLW)"}
SHARED_COLOURS = ("#fde0dd", "#e5f5e0", "#deebf7", "#fff7bc", "#efedf5", "#fee6ce", "#e0f3f8")


# ------------------------------------------------------------------ drawing
def svg_cell(cell, net, rattlers, px: int = 170) -> str:
    """An SVG drawing of one cell (y up), ``px`` pixels wide."""
    rmax = float(cell.radii.max())
    rmin = float(cell.radii.min())
    if cell.periodic:
        pos, _ = wrap_periodic(cell)
        L = cell.lattice
        corners = np.array([[0, 0], L[:, 0], L[:, 0] + L[:, 1], L[:, 1]])
        shifts = [i * L[:, 0] + j * L[:, 1] for i in (-1, 0, 1) for j in (-1, 0, 1)]
    else:
        pos = cell.pos
        corners = cell.verts[cell.cell_verts[0]]
        shifts = [np.zeros(2)]
    lo = corners.min(axis=0) - 0.6 * rmax
    hi = corners.max(axis=0) + 0.6 * rmax
    w, h = hi - lo
    head = (f'<svg xmlns="http://www.w3.org/2000/svg" width="{px}" height="{px * h / w:.0f}" '
            f'viewBox="{lo[0]:.3f} {-hi[1]:.3f} {w:.3f} {h:.3f}"><g transform="scale(1,-1)">')
    out = [head]
    for j, (p, r) in enumerate(zip(pos, cell.radii)):
        fc = RATTLER if j in rattlers else (SMALL if r <= rmin + 1e-12 else LARGE)
        for s in shifts:
            q = p + s
            if s.any() and ((q + r < lo).any() or (q - r > hi).any()):
                continue
            op = "" if not s.any() else ' opacity="0.3"'
            out.append(f'<circle cx="{q[0]:.3f}" cy="{q[1]:.3f}" r="{r:.3f}" fill="{fc}" stroke="#000" '
                       f'stroke-width="{0.02 * rmax:.3f}"{op}/>')
    for a, b, _ in contact_segments(cell, net):
        out.append(f'<line class="contact" x1="{a[0]:.3f}" y1="{a[1]:.3f}" x2="{b[0]:.3f}" y2="{b[1]:.3f}" '
                   f'stroke="{CONTACT}" stroke-width="{0.05 * rmax:.3f}" stroke-linecap="round"/>')
    pts = " ".join(f"{x:.3f},{y:.3f}" for x, y in corners)
    dash = f' stroke-dasharray="{0.12 * rmax:.3f} {0.08 * rmax:.3f}"' if cell.periodic else ""
    out.append(f'<polygon points="{pts}" fill="none" stroke="#000" stroke-width="{0.05 * rmax:.3f}"{dash}/>')
    if not cell.periodic:
        for x, y in corners:
            out.append(f'<circle cx="{x:.3f}" cy="{y:.3f}" r="{0.07 * rmax:.3f}" fill="#000"/>')
    out.append("</g></svg>")
    return "".join(out)


# ------------------------------------------------------------------ data
def companion_of(doc, cat: dict) -> bool:
    """Whether a mechanics companion ``doc`` was computed from catalog ``cat``: the same boundary and N
    (which every companion records), size ratio and stiffnesses, and every packing it analysed is a
    packing of the catalog with the same phi_J (40 digits) and its per-angle G0 and lambda, where given,
    lists of numbers and nulls.  Companions written before they recorded the ratio and phi_J are matched
    on what they hold."""
    if not isinstance(doc, dict) or not isinstance(doc.get("packings"), list):
        return False
    if (doc.get("bc"), doc.get("n")) != (cat.get("bc"), cat.get("n")):
        return False
    for k in ("ratio", "eps_pb", "eps_bb"):
        if k in doc and doc[k] != cat.get(k):
            return False
    phi = {e["id"]: e["phi_J"] for e in cat["packings"]}
    return all(isinstance(p, dict) and p.get("id") in phi and p.get("phi_J", phi[p["id"]]) == phi[p["id"]]
               and all(_numbers_or_none(p.get(k)) for k in ("G0", "lambda"))
               for p in doc["packings"])


def _numbers_or_none(v) -> bool:
    """A per-angle field as analyze writes it: absent, or a list of numbers and nulls."""
    return v is None or (isinstance(v, list) and all(x is None or (isinstance(x, (int, float))
                                                                   and not isinstance(x, bool)) for x in v))


def find_mechanics(catalog_file: Path, mechanics_dir: Path | None = None, cat: dict | None = None) -> dict | None:
    """The mechanics companion of a catalog: ``N<n>.fixed.mechanics.json`` or
    ``N<n>.fixed.<key>.mechanics.json`` (the default rest-length reading; `commands.analyze.companion_path`
    names a companion by its catalog's content key; also the older names ``N<n>.mechanics.json`` and,
    beside the catalog, ``<stem>.mechanics.json``) under ``<mechanics_dir>/<bc>/`` or ``<mechanics_dir>/``
    when a folder is given, and beside the catalog file; without a folder also analyze's default place,
    the user cache (every key there: this catalog's, and those of the same catalog before it gained
    packings).  Of the files found and computed from this catalog (`companion_of`: a file of another
    catalog, or one that does not parse or is not of that shape, is passed over), the newest one that
    accounts for every packing of the catalog (analysed or skipped), else the newest one; None when there
    is none."""
    from .commands.analyze import companion_dir

    catalog_file = Path(catalog_file)
    cat = cat if cat is not None else json.loads(catalog_file.read_text())
    bc, n = str(cat.get("bc")), cat.get("n")
    names = [f"N{n}.fixed.mechanics.json", f"N{n}.mechanics.json"]
    keyed = f"N{n}.fixed.*.mechanics.json"          # analyze's default names, one per catalog content
    cands = ([d / m for d in (mechanics_dir / bc, mechanics_dir) for m in names]
             + [c for d in (mechanics_dir / bc, mechanics_dir) for c in sorted(d.glob(keyed))]
             if mechanics_dir else [])
    cands += [catalog_file.with_name(m) for m in names + [catalog_file.stem + ".fixed.mechanics.json",
                                                           catalog_file.stem + ".mechanics.json"]]
    if not mechanics_dir:
        cache = companion_dir(cat)
        cands += sorted(cache.glob(keyed)) + [cache / names[0]]
    ids = {e["id"] for e in cat["packings"]}
    best, best_rank = None, None
    for c in dict.fromkeys(cands):
        if not c.is_file():
            continue
        try:
            doc = json.loads(c.read_text())
        except (OSError, json.JSONDecodeError, UnicodeDecodeError):
            continue
        if not companion_of(doc, cat):
            continue
        seen = {p["id"] for p in doc["packings"]} | {s.get("id") for s in doc.get("skipped", [])
                                                     if isinstance(s, dict)}
        rank = (seen >= ids, c.stat().st_mtime)
        if best_rank is None or rank > best_rank:
            best, best_rank = doc, rank
    return best


def paper_order(entries: list) -> list:
    """The paper's numbering of the N = 4 configurations: fewest rattlers, then fewest contacts, then phi_J."""
    return sorted(entries, key=lambda e: (e["n_rattlers"], e["n_contacts"], float(e["phi_J"])))


def shared_networks(cat: dict, other: dict | None) -> dict:
    """id -> colour index for the packings whose contact network (graph with the walls) the other walled
    catalog (fxw <-> flw) also has; a shared network gets the same index on both pages (its rank in the
    fxw catalog's paper order)."""
    if other is None or cat["bc"] == "pbc" or other["bc"] == "pbc":
        return {}
    from .classify import graph_from_edges, same_graph

    def graphs(c):
        return [(e["id"], graph_from_edges(c["n"], e["labels"], e["graph"], True)) for e in paper_order(c["packings"])]

    fxw, flw = (cat, other) if cat["bc"] == "fxw" else (other, cat)
    g_flw = graphs(flw)
    out, rank = {}, 0
    for fid, G in graphs(fxw):
        match = [lid for lid, H in g_flw if same_graph(G, H)]
        if not match:
            continue
        if cat is fxw:
            out[fid] = rank
        else:
            for lid in match:
                out[lid] = rank
        rank += 1
    return out


def count_passes(cat: dict) -> list:
    """The passes whose counts a catalog page shows, each with its total of accepted samples (summed
    once per page): the paper pass (``count``) where the catalog has one or has no discovery pass, and
    the discovery pass (``discover_count``) where it has one.  ``key`` is the card's data attribute,
    ``label`` the word on the card ("count" when the paper pass is shown alone)."""
    discovery = bool(cat.get("discover_samples"))
    passes = []
    if cat["samples"] or not discovery:
        passes.append({"key": "count", "field": "count", "label": "paper" if discovery else "count"})
    if discovery:
        passes.append({"key": "dcount", "field": "discover_count", "label": "discovery"})
    for p in passes:
        p["total"] = sum(x.get(p["field"], 0) for x in cat["packings"]) or 1
        p["sort"] = "count" if p["label"] == "count" else f"{p['label']} count"
    return passes


def _counts(e: dict, passes: list) -> str:
    """The card's count line: the packing's samples in each pass of `count_passes`, with its share of
    that pass's accepted samples, and its seed."""
    parts = [f"{p['label']} {e.get(p['field'], 0)} ({100.0 * e.get(p['field'], 0) / p['total']:.3f}&nbsp;%)"
             for p in passes]
    return ", ".join(parts) + f", seed {e['seed']}"


def _card(e: dict, passes: list, svg: str, mech: dict | None, number: int | None, shade: int | None) -> str:
    phi = float(e["phi_J"])
    data = {"id": e["id"], "phi": repr(phi), "nc": e["n_contacts"], "nr": e["n_rattlers"],
            "stab": e["stability"], "count": e["count"], "dcount": e.get("discover_count", 0)}
    rows = [f"<b>{'configuration ' + str(number) if number else 'id ' + str(e['id'])}</b>"
            + (f" <span class='muted'>(id {e['id']})</span>" if number else ""),
            f"&phi;<sub>J</sub> = {html.escape(e['phi_J'][:12])}",
            f"N<sub>c</sub> = {e['n_contacts']}, N<sub>d</sub> = {e['n_dof']}, N<sub>r</sub> = {e['n_rattlers']}",
            f"<span class='stab {e['stability']}'>{e['stability']}</span>",
            _counts(e, passes)]
    if mech is not None:
        g0 = [v for v in (mech.get("G0") or []) if v is not None]
        lam = [v for v in (mech.get("lambda") or []) if v is not None]
        if g0:
            data["g0"] = f"{float(np.mean(g0)):.6g}"
            rows.append(f"G<sub>0</sub>(&theta;) in [{min(g0):.3g}, {max(g0):.3g}]")
        if lam:
            data["lam"] = f"{float(np.mean(lam)):.6g}"
            data["lampos"] = int(max(lam) > 0)
            rows.append(f"&lambda;(&theta;) in [{min(lam):.3g}, {max(lam):.3g}]")
    attrs = " ".join(f'data-{k}="{html.escape(str(v))}"' for k, v in data.items())
    style = f' style="background:{SHARED_COLOURS[shade % len(SHARED_COLOURS)]}"' if shade is not None else ""
    return (f'<figure class="card" {attrs}{style}>{svg}<figcaption>{"<br>".join(rows)}</figcaption></figure>')


def _asset(name: str) -> str:
    return (ASSETS / name).read_text()


def _page(title: str, body: str, script: bool = True) -> str:
    js = f"<script>\n{_asset('gallery.js')}\n</script>" if script else ""
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<style>\n{_asset('gallery.css')}\n</style></head><body>\n{body}\n{js}\n</body></html>\n")


def legend(bc: str) -> str:
    frame = {"pbc": "periodic box dashed, periodic images faded", "fxw": "fixed walls black",
             "flw": "wall springs black, vertices as dots"}.get(bc, "")
    return (f"<p class='legend'><span class='sw' style='background:{SMALL}'></span>small disk (&sigma; = 1) "
            f"<span class='sw' style='background:{LARGE}'></span>large disk (&sigma; = 1.4) "
            f"<span class='sw' style='background:{RATTLER}'></span>rattler <span class='ln'></span>contact; "
            f"{frame}</p>")


MAX_CARDS = 2000   # cards a page draws by default (a card is ~7 kB: fxw N = 10 would be a page of ~70 MB)


def drawn_entries(cat: dict, max_cards: int = MAX_CARDS) -> list:
    """The packings a page draws: every one, or, above ``max_cards`` (0: no limit), the ``max_cards``
    seen in the most samples (paper and discovery counts summed; ties by id), in id order."""
    entries = cat["packings"]
    if max_cards and len(entries) > max_cards:
        entries = sorted(entries, key=lambda e: (-(e.get("count", 0) + e.get("discover_count", 0)), e["id"]))
        entries = entries[:max_cards]
    return sorted(entries, key=lambda e: e["id"])


def catalog_page(cat: dict, mech_doc: dict | None, other: dict | None = None, max_cards: int = MAX_CARDS) -> str:
    """The HTML page of one catalog (at most ``max_cards`` packings drawn: `drawn_entries`)."""
    from .catalog import entry_cell, provenance
    from .contacts import analyze

    bc, n = cat["bc"], cat["n"]
    mech = {m["id"]: m for m in (mech_doc or {}).get("packings", [])}
    paper = n == 4
    entries = drawn_entries(cat, max_cards)
    if paper:
        entries = paper_order(entries)
    left_out = len(cat["packings"]) - len(entries)
    shades = shared_networks(cat, other) if paper else {}
    passes = count_passes(cat)
    cards = []
    for k, e in enumerate(entries):
        cell = entry_cell(cat, e["id"])
        net = analyze(cell, with_hessian=False)
        svg = svg_cell(cell, net, set(e["rattlers"]), px=150 if paper else 136)
        cards.append(_card(e, passes, svg, mech.get(e["id"]), k + 1 if paper else None, shades.get(e["id"])))
    c = cat["completeness"]
    has_mech = bool(mech)
    # a catalog without a paper pass offers no sort or filter by its (all zero) counts
    sort_opts = [("id", "id"), ("phi", "phi_J"), *[(p["key"], p["sort"]) for p in passes], ("nc", "N_c"),
                 ("nr", "N_r")]
    if paper:
        sort_opts.insert(0, ("paper", "paper order"))
    if has_mech:
        sort_opts += [("g0", "mean G0"), ("lam", "mean lambda")]
    opts = "".join(f'<option value="{v}">{t}</option>' for v, t in sort_opts)
    mech_filter = ("<label><input type='checkbox' id='lampos'> &lambda;(&theta;) &gt; 0 for some &theta;</label>"
                   if has_mech else "")
    shared = ("<p class='muted'>Coloured backgrounds: contact networks that the "
              f"{'flw' if bc == 'fxw' else 'fxw'} N = 4 cells share (as in the paper's figure of the N = 4 "
              "cells).</p>" if shades else "")
    mech_note = ("" if has_mech else "<p class='muted'>No mechanics companion found: run <code>enumjam analyze "
                 f"--catalog {bc}/N{n}</code> and rebuild the gallery to see G<sub>0</sub> and &lambda;.</p>")
    # the count filter reads the first pass; with both, a select chooses
    first = passes[0]["key"]
    count_label = passes[0]["sort"] if len(passes) == 1 else "count"
    count_pass = ("" if len(passes) == 1 else
                  "<label>in <select id='countpass'>" + "".join(
                      f"<option value='{p['key']}'{' selected' if p['key'] == first else ''}>{p['label']} pass</option>"
                      for p in passes) + "</select></label>")
    b = cat["by_stability"]
    body = f"""<header><a href="index.html">&larr; all catalogs</a>
<h1>{BC_NAMES.get(bc, bc)}, N = {n}</h1>
<p id="summary">{len(cat['packings']):,} distinct packings from {provenance(cat)};
iso/hypo/hyperstatic {b['isostatic']}/{b['hypostatic']}/{b['hyperstatic']};
singletons {c['singletons']}, Good-Turing unseen {c['good_turing_unseen']:.1e}, Chao1 {c['chao1']:.1f}.
Pressure of the drawings p<sub>t</sub> = {cat['p_target']:g}; units &sigma;<sub>s</sub>,
&epsilon;<sub>pp</sub>/&sigma;<sub>s</sub><sup>2</sup>.</p>
{legend(bc)}{shared}{mech_note}{_left_out_note(cat, entries, passes, left_out)}</header>
<form id="controls" onsubmit="return false">
<label>sort <select id="sort">{opts}</select></label>
<label><input type="checkbox" id="desc"> descending</label>
<span class="group">stability
<label><input type="checkbox" class="stab" value="isostatic" checked> iso</label>
<label><input type="checkbox" class="stab" value="hypostatic" checked> hypo</label>
<label><input type="checkbox" class="stab" value="hyperstatic" checked> hyper</label></span>
<label>rattlers <select id="rattlers"><option value="any">any</option><option value="none">none</option>
<option value="some">some</option></select></label>
<label>{count_label} &ge; <input type="number" id="mincount" value="0" min="0"
step="1" data-key="{first}"></label>{count_pass}
{mech_filter}
<span id="shown">{len(entries)} of {len(entries)} shown</span></form>
<main id="grid" class="{'paper' if paper else 'grid'}">
{chr(10).join(cards)}
</main>"""
    return _page(f"enumjam {bc} N={n}", body)


def _left_out_note(cat: dict, entries: list, passes: list, left_out: int) -> str:
    """The line that says which packings a capped page draws and where the rest are."""
    if not left_out:
        return ""
    seen = sum(e.get(p["field"], 0) for e in entries for p in passes)
    total = sum(p["total"] for p in passes)
    return (f"<p class='muted' id='capped'>Drawn: the {len(entries):,} packings seen in the most samples "
            f"({100.0 * seen / total:.1f} % of the accepted samples); the other {left_out:,} are in the catalog "
            f"file, and <code>enumjam gallery --catalog {cat['bc']}/N{cat['n']} --max-cards 0</code> draws every "
            "one.</p>")


def index_page(rows: list) -> str:
    trs = "".join(f"<tr><td><a href='{r['href']}'>{r['bc']}</a></td><td>{r['n']}</td><td>{r['packings']}</td>"
                  f"<td>{r['samples']:,}</td><td>{r['discover_samples']:,}</td>"
                  f"<td>{r['iso']}/{r['hypo']}/{r['hyper']}</td>"
                  f"<td>{format(r['unseen'], '.1e') if r['unseen'] else '0'}</td>"
                  f"<td>{'yes' if r['complete'] else 'no'}</td>"
                  f"<td>{'yes' if r['mechanics'] else 'no'}</td></tr>" for r in rows)
    body = f"""<header><h1>enumjam catalog gallery</h1>
<p>Every distinct mechanically stable packing of N bidisperse disks (half small, &sigma; = 1; half large,
&sigma; = 1.4) in a periodic cell (pbc), between fixed walls (fxw) or flexible walls (flw), at the target
pressure of the jamming protocol (docs/model.md).</p>
<p>Samples: the paper protocol's (whose frequencies the paper's statistics use) and the discovery
protocol's (docs/discovery.md), on whose samples the completeness is judged (on the paper pass's in a
catalog without a discovery pass): complete when the
Good-Turing estimate of the probability that the next sample is a packing not yet seen is below 1e-5,
with every paper-pass packing reached and enough samples.</p></header>
<table id="index"><thead><tr><th>boundary</th><th>N</th><th>packings</th><th>paper samples</th>
<th>discovery samples</th><th>iso/hypo/hyper</th><th>unseen (Good-Turing)</th><th>complete</th>
<th>mechanics</th></tr></thead><tbody>{trs}</tbody></table>"""
    return _page("enumjam catalog gallery", body, script=False)


MARKER = ".enumjam-gallery"


def check_out(out: Path) -> None:
    """Refuse a folder that holds files and is not a gallery written before (nothing is silently replaced)."""
    from .errors import EnumjamError

    if out.exists() and not out.is_dir():
        raise EnumjamError(f"--out {out} is a file, not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / MARKER).is_file():
        raise EnumjamError(f"--out {out} holds files that are not an enumjam gallery: choose another folder")


def build_gallery(out, files: list, mechanics_dir=None, log=print, max_cards: int = MAX_CARDS) -> list:
    """Write ``index.html`` and ``<bc>_N<n>.html`` for every catalog file into ``out``; return the pages
    (each draws at most ``max_cards`` packings, 0: all; `drawn_entries`).
    Every catalog is read and the folder made before anything is written or logged (a bad catalog, or a
    folder inside a file or on a read-only mount, is one EnumjamError)."""
    from .catalog import load
    from .errors import EnumjamError

    out = Path(out)
    check_out(out)
    if mechanics_dir is not None and not Path(mechanics_dir).is_dir():
        raise EnumjamError(f"--mechanics {mechanics_dir} is not a folder (it holds the mechanics companions "
                           f"<bc>/N<n>.fixed.<key>.mechanics.json that `enumjam analyze` writes)")
    cats = {}
    for f in files:
        cat = load(f)
        cats[(cat["bc"], cat["n"])] = (Path(f), cat)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EnumjamError(f"--out {out} cannot be made: {exc.strerror}") from None
    (out / MARKER).write_text("written by enumjam gallery; the pages here are regenerated by it\n")
    log(f"gallery: {len(files)} catalogs -> {out}/")
    rows, pages = [], []
    for (bc, n), (f, cat) in sorted(cats.items(), key=lambda kv: (["pbc", "fxw", "flw"].index(kv[0][0])
                                                                  if kv[0][0] in BC_NAMES else 9, kv[0][1])):
        t0 = time.perf_counter()
        mech = find_mechanics(f, Path(mechanics_dir) if mechanics_dir else None, cat)
        other = {"fxw": "flw", "flw": "fxw"}.get(bc)
        other_cat = cats.get((other, n), (None, None))[1]
        name = f"{bc}_N{n}.html"
        _write_text(out / name, catalog_page(cat, mech, other_cat, max_cards))
        pages.append(out / name)
        b = cat["by_stability"]
        rows.append({"href": name, "bc": bc, "n": n, "packings": len(cat["packings"]), "samples": cat["samples"],
                     "discover_samples": cat.get("discover_samples", 0),
                     "unseen": cat["completeness"]["good_turing_unseen"],
                     "complete": cat["completeness"]["complete"],
                     "iso": b["isostatic"], "hypo": b["hypostatic"], "hyper": b["hyperstatic"],
                     "mechanics": mech is not None})
        drawn = min(len(cat["packings"]), max_cards or len(cat["packings"]))
        log(f"  {name}: {len(cat['packings'])} packings{' with mechanics' if mech else ''}"
            f"{f', {drawn} drawn' if drawn < len(cat['packings']) else ''} "
            f"({time.perf_counter() - t0:.1f} s)")
    _write_text(out / "index.html", index_page(rows))
    return [out / "index.html", *pages]


def _write_text(path: Path, text: str) -> None:
    """Write through a temporary file and rename (a reader never sees half a page)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
