"""The catalog gallery in a real headless browser (Debian's chromium, driven over the DevTools
protocol with a minimal websocket client): every page loads without console errors, shows as many
packings as its catalog holds, and the filters and the sort change what is shown as the catalog says."""
import base64
import contextlib
import json
import os
import shutil
import socket
import struct
import subprocess
import time
import urllib.parse

import pytest

from enumjam.catalog import load
from enumjam.gallery import MAX_CARDS, build_gallery, paper_order
from enumjam.library import catalog_files

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--remote-debugging-port=0"]


class DevTools:
    """A DevTools-protocol session over one websocket (RFC 6455 framing, text frames, flat sessions)."""

    def __init__(self, url: str):
        u = urllib.parse.urlparse(url)
        self.sock = socket.create_connection((u.hostname, u.port), timeout=60)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET {u.path} HTTP/1.1\r\nHost: {u.hostname}:{u.port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n")
                          .encode())
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            self.buf += self.sock.recv(4096)
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        assert b" 101 " in head.split(b"\r\n")[0], head
        self.next_id = 0
        self.events = []

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 16)
            if not chunk:
                raise ConnectionError("devtools socket closed")
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def _recv(self) -> dict:
        data = b""
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            data += self._read(n)
            if b0 & 0x80:
                return json.loads(data)

    def _send(self, obj):
        payload = json.dumps(obj).encode()
        mask = os.urandom(4)
        n = len(payload)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack(">H", n)
                                if n < 1 << 16 else bytes([0x80 | 127]) + struct.pack(">Q", n))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(payload)))

    def call(self, method, session=None, **params):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params}
        if session:
            msg["sessionId"] = session
        self._send(msg)
        while True:
            m = self._recv()
            if m.get("id") == self.next_id:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)

    def wait_event(self, method, timeout=60):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            for i, m in enumerate(self.events):
                if m.get("method") == method:
                    return self.events.pop(i)
            self.events.append(self._recv())
        raise TimeoutError(method)


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    """Headless chromium over DevTools; the tests that use it are skipped where it is not installed."""
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (apt-get install chromium)")
    profile = tmp_path_factory.mktemp("chromium-profile")
    proc = subprocess.Popen([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    port_file = profile / "DevToolsActivePort"
    t0 = time.monotonic()
    while not (port_file.is_file() and len(port_file.read_text().splitlines()) >= 2):
        if time.monotonic() - t0 > 60 or proc.poll() is not None:
            proc.kill()
            pytest.fail("chromium did not open its DevTools port")
        time.sleep(0.1)
    port, path = port_file.read_text().splitlines()[:2]
    dt = DevTools(f"ws://127.0.0.1:{port}{path}")
    try:
        yield dt
    finally:
        with contextlib.suppress(Exception):     # the browser may already be gone
            dt.call("Browser.close")
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def open_page(dt, url):
    """Load ``url`` in a fresh tab; return (session, console errors and exceptions seen while loading)."""
    target = dt.call("Target.createTarget", url="about:blank")["targetId"]
    s = dt.call("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
    for dom in ("Runtime", "Log", "Page"):
        dt.call(f"{dom}.enable", session=s)
    dt.events.clear()
    dt.call("Page.navigate", session=s, url=url)
    dt.wait_event("Page.loadEventFired")
    dt.call("Runtime.evaluate", session=s, expression="1")      # let pending console events arrive
    return s, console_errors(dt, s)


def console_errors(dt, s) -> list:
    errs = []
    for m in dt.events:
        if m.get("sessionId") != s:
            continue
        p = m.get("params", {})
        if m.get("method") == "Runtime.exceptionThrown":
            errs.append(p["exceptionDetails"].get("exception", {}).get("description") or p["exceptionDetails"]["text"])
        elif m.get("method") == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert", "warning"):
            errs.append(" ".join(str(a.get("value", a.get("description"))) for a in p.get("args", [])))
        elif m.get("method") == "Log.entryAdded" and p["entry"]["level"] in ("error", "warning"):
            errs.append(p["entry"]["text"])
    return errs


def js(dt, s, expr):
    r = dt.call("Runtime.evaluate", session=s, expression=expr, returnByValue=True)
    assert "exceptionDetails" not in r, r
    return r["result"].get("value")


def set_value(dt, s, el_id, value, event="change"):
    """Set a form control's value and fire the event the page listens to."""
    js(dt, s, f"(e => {{ e.value = '{value}'; e.dispatchEvent(new Event('{event}')); }})"
              f"(document.getElementById('{el_id}'))")


VISIBLE = "Array.from(document.querySelectorAll('.card')).filter(c => c.offsetParent !== null).length"


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    out = tmp_path_factory.mktemp("gallery")
    files = catalog_files()
    build_gallery(out, files, log=lambda m: None)
    return out, {(c["bc"], c["n"]): c for c in map(load, files)}


def test_the_checker_sees_console_errors(browser, tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text("<!DOCTYPE html><html><body><script>undefined_function();</script></body></html>")
    _, errs = open_page(browser, bad.as_uri())
    assert errs and "undefined_function" in errs[0]


def test_index_links_every_catalog(browser, site):
    out, cats = site
    s, errs = open_page(browser, (out / "index.html").as_uri())
    assert errs == []
    links = js(browser, s, "Array.from(document.querySelectorAll('#index a')).map(a => a.getAttribute('href'))")
    assert sorted(links) == sorted(f"{bc}_N{n}.html" for bc, n in cats)
    # each row: the catalog's paper and discovery samples and its completeness, as the file says
    rows = js(browser, s, "Array.from(document.querySelectorAll('#index tbody tr'))"
                          ".map(r => Array.from(r.cells).map(c => c.textContent))")
    head = js(browser, s, "Array.from(document.querySelectorAll('#index th')).map(c => c.textContent)")
    col = {h: i for i, h in enumerate(head)}
    for r in rows:
        cat = cats[(r[col["boundary"]], int(r[col["N"]]))]
        assert int(r[col["packings"]]) == len(cat["packings"])
        assert int(r[col["paper samples"]].replace(",", "")) == cat["samples"]
        assert int(r[col["discovery samples"]].replace(",", "")) == cat.get("discover_samples", 0)
        assert r[col["complete"]] == ("yes" if cat["completeness"]["complete"] else "no")


def samples_of(e: dict) -> int:
    return e.get("count", 0) + e.get("discover_count", 0)


def assert_the_most_sampled_are_drawn(cat: dict, ids: list, k: int) -> list:
    """A page of a catalog above k packings draws k of them, none seen in fewer samples than one it
    leaves out; returns the drawn packings."""
    drawn = [e for e in cat["packings"] if e["id"] in set(ids)]
    assert len(ids) == len(set(ids)) == len(drawn) == min(k, len(cat["packings"]))
    rest = [e for e in cat["packings"] if e["id"] not in set(ids)]
    if rest:
        assert min(map(samples_of, drawn)) >= max(map(samples_of, rest))
    return drawn


@pytest.mark.parametrize("key", [(bc, n) for bc in ("pbc", "fxw", "flw") for n in (2, 4, 6, 8)]
                         + [("pbc", 10), ("fxw", 10)])
def test_page_shows_the_catalog_and_filters_it(browser, site, key):
    out, cats = site
    if key not in cats:
        pytest.skip(f"no committed catalog {key}")
    cat = cats[key]
    s, errs = open_page(browser, (out / f"{key[0]}_N{key[1]}.html").as_uri())
    assert errs == []
    ids = js(browser, s, "Array.from(document.querySelectorAll('.card')).map(c => +c.dataset.id)")
    packs = assert_the_most_sampled_are_drawn(cat, ids, MAX_CARDS)
    assert js(browser, s, VISIBLE) == len(packs)
    assert js(browser, s, "document.getElementById('shown').textContent") == f"{len(packs)} of {len(packs)} shown"
    # every card draws its disks (a pbc drawing adds faded images)
    n_disks = js(browser, s, "Math.min(...Array.from(document.querySelectorAll('.card svg'))"
                             ".map(g => g.querySelectorAll('circle:not([opacity])').length))")
    assert n_disks >= cat["n"]
    # stability filter: hide the most common class; what remains is what the catalog says
    stabs = [e["stability"] for e in packs]
    common = max(set(stabs), key=stabs.count)
    js(browser, s, f"document.querySelector('input.stab[value={common}]').click()")
    assert js(browser, s, VISIBLE) == sum(1 for x in stabs if x != common)
    js(browser, s, f"document.querySelector('input.stab[value={common}]').click()")
    # count filter: a threshold above the median count (of the paper pass; of the discovery pass in a
    # catalog without a paper pass, which the page then filters by)
    first = "count" if cat["samples"] or not cat.get("discover_samples") else "discover_count"
    counts = sorted(e[first] for e in packs)
    thr = counts[len(counts) // 2] + 1
    set_value(browser, s, "mincount", thr, "input")
    assert js(browser, s, VISIBLE) == sum(1 for c in counts if c >= thr)
    if len(packs) > 1 and counts[-1] > counts[0]:
        assert js(browser, s, VISIBLE) < len(packs)
    set_value(browser, s, "mincount", 0, "input")
    if cat.get("discover_samples"):
        dcounts = sorted(e["discover_count"] for e in packs)
        if cat["samples"]:
            # both passes: the same filter on the discovery pass's counts, chosen in the page
            thr = dcounts[len(dcounts) // 2] + 1
            set_value(browser, s, "countpass", "dcount")
            set_value(browser, s, "mincount", thr, "input")
            assert js(browser, s, VISIBLE) == sum(1 for c in dcounts if c >= thr)
            set_value(browser, s, "mincount", 0, "input")
            set_value(browser, s, "countpass", "count")
        else:
            # no paper pass: nothing offers its (all zero) counts
            assert js(browser, s, "document.getElementById('countpass')") is None
            opts = js(browser, s, "Array.from(document.querySelectorAll('#sort option')).map(o => o.value)")
            assert "count" not in opts
        # the sort by the discovery counts
        set_value(browser, s, "sort", "dcount")
        got = js(browser, s, "Array.from(document.querySelectorAll('.card')).map(c => +c.dataset.dcount)")
        assert got == sorted(got) and sorted(got) == dcounts
    # rattler filter
    set_value(browser, s, "rattlers", "none")
    assert js(browser, s, VISIBLE) == sum(1 for e in packs if e["n_rattlers"] == 0)
    set_value(browser, s, "rattlers", "any")
    # sort by phi_J, descending: the shown order is the catalog's
    set_value(browser, s, "sort", "phi")
    js(browser, s, "document.getElementById('desc').click()")
    ids = js(browser, s, "Array.from(document.querySelectorAll('.card')).map(c => +c.dataset.id)")
    want = [e["id"] for e in sorted(packs, key=lambda e: -float(e["phi_J"]))]
    assert ids == want
    if key[1] == 4:   # the paper's figure: configurations 1..k in one strip, in the paper's order
        set_value(browser, s, "sort", "paper")
        js(browser, s, "document.getElementById('desc').click()")
        ids = js(browser, s, "Array.from(document.querySelectorAll('.card')).map(c => +c.dataset.id)")
        assert ids == [e["id"] for e in paper_order(packs)]
        tops = js(browser, s, "Array.from(document.querySelectorAll('.card')).map(c => c.getBoundingClientRect().top)")
        assert max(tops) - min(tops) < 1
    assert console_errors(browser, s) == []


def test_a_page_of_a_large_catalog_draws_the_most_sampled_packings(browser, tmp_path):
    """`enumjam gallery --max-cards K`: a catalog of more than K packings is drawn by its K most sampled,
    and the page says how many it leaves out and how to draw them all; the default is the library's."""
    from enumjam.cli import main
    from enumjam.commands import gallery as command
    from enumjam.library import resolve

    assert command.MAX_CARDS == MAX_CARDS
    cat = load(resolve("fxw/N8"))
    k = 100
    assert len(cat["packings"]) > k
    assert main(["gallery", "--out", str(tmp_path / "g"), "--catalog", "fxw/N8", "--max-cards", str(k)]) == 0
    s, errs = open_page(browser, (tmp_path / "g" / "fxw_N8.html").as_uri())
    assert errs == []
    ids = js(browser, s, "Array.from(document.querySelectorAll('.card')).map(c => +c.dataset.id)")
    assert_the_most_sampled_are_drawn(cat, ids, k)
    assert js(browser, s, "document.getElementById('shown').textContent") == f"{k} of {k} shown"
    summary = js(browser, s, "document.getElementById('summary').textContent")
    assert summary.startswith(f"{len(cat['packings']):,} distinct packings")     # the catalog's, not the drawn
    note = js(browser, s, "document.getElementById('capped').textContent")
    assert f"the other {len(cat['packings']) - k:,} are in the catalog file" in note and "--max-cards 0" in note
    assert main(["gallery", "--out", str(tmp_path / "g"), "--catalog", "fxw/N8", "--max-cards", "0"]) == 0
    s, errs = open_page(browser, (tmp_path / "g" / "fxw_N8.html").as_uri())
    assert js(browser, s, VISIBLE) == len(cat["packings"])
    assert js(browser, s, "document.getElementById('capped')") is None
    assert console_errors(browser, s) == []


def test_mechanics_companion_is_shown_and_filterable(browser, tmp_path):
    """With `enumjam analyze` output, cards show G0 and lambda and the lambda > 0 filter keeps exactly the
    packings whose lambda(theta) is positive somewhere in the companion."""
    from enumjam.cli import main
    from enumjam.library import resolve

    mech = tmp_path / "mech" / "fxw" / "N4.mechanics.json"
    mech.parent.mkdir(parents=True)
    assert main(["analyze", "--catalog", str(resolve("fxw/N4")), "--theta-steps", "4",
                 "--pressures", "1e-7:1e-4:3", "--out", str(mech)]) == 0
    doc = json.loads(mech.read_text())
    out = tmp_path / "site"
    build_gallery(out, [resolve("fxw/N4")], mechanics_dir=tmp_path / "mech", log=lambda m: None)
    s, errs = open_page(browser, (out / "fxw_N4.html").as_uri())
    assert errs == []
    with_g0 = js(browser, s, "document.querySelectorAll('.card[data-g0]').length")
    assert with_g0 == sum(1 for p in doc["packings"] if p["G0"])
    js(browser, s, "document.getElementById('lampos').click()")
    shown = js(browser, s, "Array.from(document.querySelectorAll('.card')).filter(c => c.offsetParent !== null)"
                           ".map(c => +c.dataset.id)")
    assert sorted(shown) == sorted(p["id"] for p in doc["packings"] if p["lambda"] and max(p["lambda"]) > 0)
    assert console_errors(browser, s) == []


def test_gallery_never_replaces_foreign_files(tmp_path):
    from enumjam.cli import main

    out = tmp_path / "site"
    out.mkdir()
    (out / "index.html").write_text("mine")
    assert main(["gallery", "--out", str(out), "--catalog", "pbc/N2"]) == 2
    assert (out / "index.html").read_text() == "mine"
    assert main(["gallery", "--out", str(tmp_path / "g"), "--catalog", "pbc/N2"]) == 0
    assert main(["gallery", "--out", str(tmp_path / "g"), "--catalog", "pbc/N2"]) == 0   # its own: rebuilt
    assert main(["gallery", "--out", str(tmp_path / "g"), "--catalog", "pbc/N3"]) == 2


def test_the_gallery_finds_the_companion_where_analyze_writes_it(tmp_path, monkeypatch):
    """`enumjam analyze --catalog fxw/N4` with no --out writes into the user cache; `enumjam gallery` with no
    --mechanics then shows G0 and lambda on exactly the packings the companion analysed; a companion of
    another N, or of another catalog's packings (a phi_J that differs), in that place is not taken."""
    from enumjam.cli import main
    from enumjam.commands.analyze import companion_path
    from enumjam.gallery import find_mechanics
    from enumjam.library import resolve

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    cat4 = resolve("fxw/N4")
    assert find_mechanics(cat4) is None
    assert main(["analyze", "--catalog", str(cat4), "--theta-steps", "4", "--pressures", "1e-7:1e-4:3"]) == 0
    comp = companion_path(cat4)
    assert comp.is_file() and comp.is_relative_to(tmp_path / "cache")
    doc = json.loads(comp.read_text())
    assert find_mechanics(cat4) == doc
    page = build_gallery(tmp_path / "site", [cat4], log=lambda m: None)[1].read_text()
    assert page.count("data-g0=") == sum(1 for p in doc["packings"] if p["G0"]) > 0
    wrong = companion_path(resolve("fxw/N2"))
    wrong.parent.mkdir(parents=True, exist_ok=True)
    wrong.write_text(comp.read_text())          # an N = 4 document under the N = 2 name
    assert find_mechanics(resolve("fxw/N2")) is None
    other = dict(doc, packings=[dict(p) for p in doc["packings"]])
    other["packings"][0]["phi_J"] = "0." + "1" * 40     # another catalog's packing under the same id
    comp.write_text(json.dumps(other))
    assert find_mechanics(cat4) is None


def test_analyze_of_another_catalog_of_the_same_n_keeps_the_first_companion(tmp_path, monkeypatch):
    """Two catalogs of one boundary and N -- the committed fxw N = 4 and a user's copy without its last
    packing -- get two default companions: analysing the copy leaves the committed catalog's companion
    byte for byte, and the gallery of each finds its own."""
    from enumjam.cli import main
    from enumjam.commands.analyze import catalog_key, companion_path
    from enumjam.gallery import find_mechanics
    from enumjam.library import resolve

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    cat4 = resolve("fxw/N4")
    mine = json.loads(cat4.read_text())
    last = mine["packings"].pop()
    for k, c in (("samples", "count"), ("discover_samples", "discover_count")):
        mine[k] -= last.get(c, 0)
        mine[k + "_requested"] -= last.get(c, 0)
    copy = tmp_path / "mine" / "N4.json"
    copy.parent.mkdir()
    copy.write_text(json.dumps(mine))
    assert catalog_key(mine) != catalog_key(json.loads(cat4.read_text()))
    args = ["--theta-steps", "4", "--pressures", "1e-7:1e-4:3"]
    assert main(["analyze", "--catalog", str(cat4)] + args) == 0
    first = companion_path(cat4).read_bytes()
    assert main(["analyze", "--catalog", str(copy)] + args) == 0
    assert companion_path(copy) != companion_path(cat4)
    assert companion_path(cat4).read_bytes() == first
    assert find_mechanics(cat4) == json.loads(first)
    ids = [p["id"] for p in find_mechanics(copy)["packings"]]
    assert last["id"] not in ids and ids == [p["id"] for p in json.loads(first)["packings"] if p["id"] != last["id"]]
    # --mechanics pointed at that folder (or a copy of it) finds the keyed names too
    assert find_mechanics(cat4, tmp_path / "cache" / "enumjam" / "mechanics") == json.loads(first)


def test_a_companion_of_the_wrong_shape_is_passed_over(tmp_path):
    """A hand-made companion: G0 and lambda as lists (nulls allowed) are shown; a number where the list
    belongs makes the file not a companion (the page is written without it); --mechanics naming no folder
    is refused before anything is written."""
    from enumjam.catalog import load
    from enumjam.errors import EnumjamError
    from enumjam.gallery import find_mechanics
    from enumjam.library import resolve

    f = resolve("fxw/N4")
    cat = load(f)
    e = cat["packings"][0]
    good = {"bc": "fxw", "n": 4, "packings": [{"id": e["id"], "phi_J": e["phi_J"], "G0": [0.25, None, 0.5],
                                               "lambda": [1.5, None, -0.5]}]}
    mech = tmp_path / "mech" / "fxw"
    mech.mkdir(parents=True)
    (mech / "N4.fixed.mechanics.json").write_text(json.dumps(good))
    assert find_mechanics(f, tmp_path / "mech", cat) == good
    page = build_gallery(tmp_path / "a", [f], tmp_path / "mech", log=lambda m: None)[1].read_text()
    assert page.count("data-g0=") == 1 and 'data-lam="0.5"' in page
    bad = json.loads(json.dumps(good))
    bad["packings"][0]["G0"] = 0.25
    (mech / "N4.fixed.mechanics.json").write_text(json.dumps(bad))
    assert find_mechanics(f, tmp_path / "mech", cat) is None
    page = build_gallery(tmp_path / "b", [f], tmp_path / "mech", log=lambda m: None)[1].read_text()
    assert "data-g0=" not in page and "No mechanics companion found" in page
    with pytest.raises(EnumjamError, match="is not a folder"):
        build_gallery(tmp_path / "c", [f], tmp_path / "nowhere", log=lambda m: None)
    assert not (tmp_path / "c").exists()
