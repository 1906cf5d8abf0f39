"""Reliability: catalogs that cannot be corrupted or silently replaced, signals that save, inputs refused
before any work.  Each case asserts the exit code, a single stderr line without traceback, and either that
no file changed (by hash) or that the saved catalog is the uninterrupted run's prefix.  docs/reliability.md
lists the cases."""
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from enumjam import catalog as C
from enumjam.errors import EnumjamError
from enumjam.guard import CatalogLock, lock_path
from enumjam.sampling import enumerate_packings

BC, N, SAMPLES, SEED = "fxw", 4, 40, 3
ENUM = ["enumerate", "--bc", BC, "--n", str(N), "--seed", str(SEED), "--no-progress"]


def cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "enumjam", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, check=False)


def popen(*args):
    return subprocess.Popen([sys.executable, "-m", "enumjam", *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def one_line(code, stderr, rc):
    lines = [ln for ln in stderr.strip().splitlines() if ln.strip()]
    assert rc == code, stderr
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def digest(folder) -> dict:
    """sha256 of every file under ``folder`` (new, removed or changed files all show)."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(Path(folder).rglob("*")) if p.is_file()}


def essence(cat):
    keep = ("id", "phi_J", "phi_at_target", "count", "seed", "positions", "vertices", "graph", "n_contacts")
    return ([{k: e[k] for k in keep} for e in cat["packings"]], cat["samples"], cat["rejected"], cat["failed"],
            cat["unverified_samples"])


def read_log(out):
    log = C.ResumeLog.__new__(C.ResumeLog)
    log.path, log.samples, log.classes = C.log_path(out), {}, []
    log.meta = {k: v for k, v in json.loads(C.log_path(out).read_text().splitlines()[0]).items()}
    log._read()
    return log


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted serial run: its catalog file, log, and the parsed log."""
    out = tmp_path_factory.mktemp("ref") / f"N{N}.json"
    cat = enumerate_packings(BC, N, SAMPLES, out, seed=SEED, progress=False)
    return {"out": out, "cat": cat, "log": read_log(out)}


def prefix_of_reference(reference, out):
    """Assert that the catalog saved at ``out`` is the uninterrupted run's prefix: its log holds samples
    0..k-1 with the reference's classes, and the catalog is what those samples give."""
    saved = read_log(out)
    ref = reference["log"]
    k = len(saved.samples)
    assert sorted(saved.samples) == list(range(k))
    assert all(saved.samples[i]["class"] == ref.samples[i]["class"] for i in range(k))
    ids = {e["id"] for e in saved.classes}
    expected = C.build(ref.meta, [e for e in ref.classes if e["id"] in ids], saved.samples, SAMPLES)
    cat = C.load(out)
    assert essence(cat) == essence(expected)
    return cat


def copy_reference(reference, folder, log=True):
    out = Path(folder) / f"N{N}.json"
    shutil.copy(reference["out"], out)
    if log:
        shutil.copy(C.log_path(reference["out"]), C.log_path(out))
    return out


def wait_for_samples(out, k, proc, limit=180):
    log = C.log_path(out)
    t0 = time.time()
    while time.time() - t0 < limit and proc.poll() is None:
        if log.exists() and log.read_text().count('"type":"sample"') >= k:
            return
        time.sleep(0.02)
    raise AssertionError(f"the run did not log {k} samples (rc {proc.poll()})")


# ------------------------------------------------------------------ one writer per catalog
def test_lock_names_its_holder_and_is_released(tmp_path):
    out = tmp_path / "N4.json"
    with CatalogLock(out), pytest.raises(EnumjamError, match=f"pid {os.getpid()} on "):
        CatalogLock(out).acquire()
    assert not lock_path(out).exists()
    with CatalogLock(out):          # free again
        pass


def test_two_writers_one_refused_leave_the_one_writer_catalog(reference, tmp_path):
    """Two identical runs started together: one takes the lock, the other is refused naming it (the
    refusal comes at start-up, long before the 40 samples and 6 mpmath entries of the winner are done)."""
    out = tmp_path / "N4.json"
    procs = [popen(*ENUM, "--samples", SAMPLES, "--out", out) for _ in range(2)]
    results = [(p.pid, *p.communicate(timeout=600), p.returncode) for p in procs]
    winners = [r for r in results if r[3] == 0]
    losers = [r for r in results if r[3] != 0]
    assert len(winners) == 1 and len(losers) == 1, [r[2] for r in results]
    line = one_line(2, losers[0][2], losers[0][3])
    assert f"being written by pid {winners[0][0]} on " in line
    assert essence(C.load(out)) == essence(reference["cat"])
    assert read_log(out).samples == reference["log"].samples


# ------------------------------------------------------------------ no catalog replaced by accident
def _other_catalog(reference, folder):
    cat = json.loads(reference["out"].read_text())
    cat["n"] = 6
    out = Path(folder) / "N4.json"
    out.write_text(json.dumps(cat))
    return out


def _edited(reference, folder, how):
    out = copy_reference(reference, folder)
    cat = json.loads(out.read_text())
    if how == "count":
        cat["packings"][0]["count"] += 1
    elif how == "duplicate id":
        cat["packings"][1]["id"] = cat["packings"][0]["id"]
    elif how == "phi_J":
        cat["packings"][0]["phi_J"] = "NaN"
    elif how == "positions":
        cat["packings"][0]["positions"] = cat["packings"][0]["positions"][:-1]
    elif how == "discover_count":
        cat["packings"][0]["discover_count"] = "5"
    elif how == "repaired":
        cat["repaired"] = [{"id": [99], "into": 0, "seed": 1, "count": 0, "reason": "by hand"}]
    elif how == "completeness":
        cat["completeness"] = "bad"
    out.write_text(json.dumps(cat, indent=1))
    return out


TARGETS = {
    "other N": lambda ref, d: _other_catalog(ref, d),
    "truncated": lambda ref, d: (d / "N4.json").write_text(ref["out"].read_text()[:2000]) and d / "N4.json",
    "empty list": lambda ref, d: (d / "N4.json").write_text("[]") and d / "N4.json",
    "empty file": lambda ref, d: (d / "N4.json").write_text("") or d / "N4.json",
    "no log beside it": lambda ref, d: copy_reference(ref, d, log=False),
    "hand-edited count": lambda ref, d: _edited(ref, d, "count"),
    "hand-edited id": lambda ref, d: _edited(ref, d, "duplicate id"),
    "hand-edited phi_J": lambda ref, d: _edited(ref, d, "phi_J"),
    "hand-edited positions": lambda ref, d: _edited(ref, d, "positions"),
    "hand-edited discover_count": lambda ref, d: _edited(ref, d, "discover_count"),
    "hand-edited repaired": lambda ref, d: _edited(ref, d, "repaired"),
    "hand-edited completeness": lambda ref, d: _edited(ref, d, "completeness"),
}


@pytest.mark.parametrize("case", list(TARGETS))
def test_out_that_is_not_this_runs_catalog_is_refused_untouched(reference, tmp_path, case):
    out = TARGETS[case](reference, tmp_path)
    before = digest(tmp_path)
    r = cli(*ENUM, "--samples", SAMPLES, "--out", out)
    line = one_line(2, r.stderr, r.returncode)
    assert "refusing to write" in line and "--force" in line
    assert digest(tmp_path) == before


@pytest.mark.parametrize("case", ["hand-edited count", "hand-edited id", "hand-edited phi_J", "truncated",
                                  "hand-edited discover_count", "hand-edited repaired", "hand-edited completeness"])
def test_corrupt_catalog_is_refused_by_readers(reference, tmp_path, case):
    out = TARGETS[case](reference, tmp_path)
    before = digest(tmp_path)
    for command in (["catalog", out], ["catalog", out.parent], ["gallery", "--out", tmp_path / "g", "--catalog", out]):
        r = cli(*command)
        if command[0] == "catalog" and command[1] == out.parent:     # the folder summary marks it corrupt
            assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
            continue
        one_line(2, r.stderr, r.returncode)
    assert digest(tmp_path) == before


def test_force_keeps_a_backup(tmp_path):
    out = tmp_path / "N2.json"
    out.write_text("[]")
    r = cli("enumerate", "--bc", "fxw", "--n", 2, "--samples", 3, "--out", out, "--no-progress", "--force")
    assert r.returncode == 0, r.stderr
    backups = list(tmp_path.glob("N2.json.bak-*"))
    assert len(backups) == 1 and backups[0].read_text() == "[]"
    assert C.load(out)["samples"] == 3


def test_smaller_samples_is_an_error_not_a_shrink(reference, tmp_path):
    out = copy_reference(reference, tmp_path)
    before = digest(tmp_path)
    r = cli(*ENUM, "--samples", SAMPLES // 2, "--out", out)
    line = one_line(2, r.stderr, r.returncode)
    assert "never shrunk" in line
    assert digest(tmp_path) == before


@pytest.mark.parametrize("line", ['{"hello": "world"}', '{"type":"sample","i":"3","seed":3,"class":0}',
                                  '[1, 2]', '{"type":"sample","i":5,"seed":5,"class":99}garbage'])
def test_log_with_a_foreign_line_is_refused_untouched(reference, tmp_path, line):
    out = copy_reference(reference, tmp_path)
    log = C.log_path(out)
    lines = log.read_text().splitlines()
    lines.insert(5, line)
    log.write_text("\n".join(lines) + "\n")
    before = digest(tmp_path)
    r = cli(*ENUM, "--samples", SAMPLES, "--out", out)
    msg = one_line(2, r.stderr, r.returncode)
    assert "line 6" in msg
    assert digest(tmp_path) == before


def test_interrupted_writers_temporary_file_is_harmless(reference, tmp_path):
    out = copy_reference(reference, tmp_path)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(out.read_text()[:500])                     # what a kill -9 during a write leaves
    r = cli("catalog", out)
    assert r.returncode == 0, r.stderr                         # readers see the intact catalog
    r = cli(*ENUM, "--samples", SAMPLES, "--out", out)
    assert r.returncode == 0, r.stderr
    assert not tmp.exists()
    assert essence(C.load(out)) == essence(reference["cat"])


def test_failed_write_keeps_the_old_file_and_no_temporary(tmp_path):
    out = tmp_path / "c.json"
    C.atomic_write_json(out, {"a": 1})
    with pytest.raises(TypeError):
        C.atomic_write_json(out, {"a": object()})
    assert json.loads(out.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["c.json"]


def test_catalog_json_is_strict(tmp_path):
    out = tmp_path / "c.json"
    C.atomic_write_json(out, {"x": float("nan"), "y": [1.0, float("inf")]})
    doc = json.loads(out.read_text(), parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))
    assert doc["x"] is None and doc["y"] == [1.0, None]
    assert doc["null_fields"] == {"x": "nan", "y[1]": "inf"}


def test_printed_json_is_strict(capsys):
    from enumjam.commands.common import emit_json

    emit_json({"G0": [1.0, float("nan")], "lam": float("-inf"), "ok": 2})
    doc = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"bare {c} in JSON"))
    assert doc["G0"] == [1.0, None] and doc["lam"] is None and doc["ok"] == 2
    assert set(doc["null_fields"]) == {"G0[1]", "lam"}


def test_catalog_check_allows_additional_fields(reference):
    """A later version adds fields (e.g. a discovery count per packing): still a valid catalog."""
    cat = json.loads(reference["out"].read_text())
    cat["discovery_log"] = "N4.discover.jsonl"
    for e in cat["packings"]:
        e["discover_count"] = 7
    C.check(cat)


# ------------------------------------------------------------------ signals save
@pytest.mark.parametrize("workers", [1, 2])
def test_sigterm_saves_the_uninterrupted_prefix(reference, tmp_path, workers):
    out = tmp_path / "N4.json"
    proc = popen(*ENUM, "--samples", SAMPLES, "--out", out, "--workers", workers)
    wait_for_samples(out, 3, proc)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert "SIGTERM" in one_line(143, err, proc.returncode)
    cat = prefix_of_reference(reference, out)
    assert 1 <= cat["samples"] < SAMPLES
    assert not lock_path(out).exists() and not out.with_name(out.name + ".tmp").exists()


def _children(pid):
    with open(f"/proc/{pid}/task/{pid}/children") as fh:
        return [int(c) for c in fh.read().split()]


def test_worker_killed_mid_task_saves_and_exits_75(reference, tmp_path):
    out = tmp_path / "N4.json"
    proc = popen(*ENUM, "--samples", SAMPLES, "--out", out, "--workers", 2)
    wait_for_samples(out, 3, proc)
    kids = _children(proc.pid)
    assert kids, "no worker processes"
    os.kill(kids[0], signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    line = one_line(75, err, proc.returncode)
    assert "worker" in line and "resume" in line
    prefix_of_reference(reference, out)
    r = cli(*ENUM, "--samples", SAMPLES, "--out", out)         # and the same command resumes it
    assert r.returncode == 0, r.stderr
    assert essence(C.load(out)) == essence(reference["cat"])


_IDLE_WORKER_KILLED = """
import os, signal, sys, tempfile, time
from concurrent.futures.process import BrokenProcessPool
from enumjam.guard import install_signal_handlers
from enumjam.sampling import Runner

def nap(path):
    with open(path, "w") as fh:
        fh.write(str(os.getpid()))
    time.sleep(3)

install_signal_handlers()                    # as the command line runs: workers ignore SIGTERM
mark = os.path.join(tempfile.mkdtemp(), "busy")
try:
    with Runner(workers=2) as r:
        busy = r.submit(nap, mark)
        while not os.path.exists(mark) or not open(mark).read():
            time.sleep(0.01)
        time.sleep(0.3)                      # the other worker waits for a task, holding the queue lock
        idle = [p.pid for p in r._ex._processes.values() if p.pid != int(open(mark).read())]
        os.kill(idle[0], signal.SIGKILL)
        busy.result()
except BrokenProcessPool:
    print("broken")
"""


def test_pool_with_a_killed_worker_stops():
    """A worker killed while it waits for a task dies holding the task queue's lock: the pool must
    still stop (its survivors ignore SIGTERM), not hang the run forever."""
    r = subprocess.run([sys.executable, "-c", _IDLE_WORKER_KILLED], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["broken"]


def test_dask_scheduler_gone_mid_run_saves_and_exits_75(reference, tmp_path):
    pytest.importorskip("distributed")
    port = 8786 + os.getpid() % 1000
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "False"}
    sched = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--port", str(port),
                              "--dashboard-address", ":0", "--no-show"], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, env=env)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                               "--nworkers", "1", "--nthreads", "1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        out = tmp_path / "N4.json"
        time.sleep(3)
        proc = popen(*ENUM, "--samples", SAMPLES, "--out", out, "--scheduler", f"tcp://127.0.0.1:{port}")
        wait_for_samples(out, 3, proc)
        sched.kill()
        _, err = proc.communicate(timeout=180)
        line = one_line(75, err, proc.returncode)
        assert "scheduler" in line
        prefix_of_reference(reference, out)
    finally:
        for p in (worker, sched):
            p.kill()
            p.wait()


# ------------------------------------------------------------------ input files
@pytest.fixture(scope="module")
def cell_json(tmp_path_factory):
    r = cli("jam", "--bc", "flw", "--n", 4, "--seed", 3, "--json")
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


CELL_EDITS = {
    "NaN position": lambda d: d["positions"][0].__setitem__(0, float("nan")),
    "inf radius": lambda d: d["radii"].__setitem__(1, float("inf")),
    "negative radius": lambda d: d["radii"].__setitem__(1, -0.5),
    "positions of the wrong shape": lambda d: d["positions"].pop(),
    "vertex as a string": lambda d: d["vertices"][0].__setitem__(0, "left"),
    "NaN rest length": lambda d: d["rest"].__setitem__(0, float("nan")),
    "unknown boundary": lambda d: d.__setitem__("bc", "box"),
    "no radii": lambda d: d.pop("radii"),
    "infinite eps_bb": lambda d: d.__setitem__("eps_bb", float("inf")),
    "spring to a missing vertex": lambda d: d["springs"][0].__setitem__(1, 99),
    "cell_start past the disks": lambda d: d.__setitem__("cell_start", [0, 99]),
    "one rest length for four springs": lambda d: d.__setitem__("rest", d["rest"][:1]),
    "every disk at one point": lambda d: d.__setitem__("positions", [d["positions"][0]] * len(d["positions"])),
    "a wall of a missing vertex": lambda d: d["cell_verts"][0].__setitem__(3, 99),
}


@pytest.mark.parametrize("case", list(CELL_EDITS))
@pytest.mark.parametrize("command", [["modes"], ["tessellate", "--size", "1", "--no-single"]])
def test_bad_cell_file_is_refused_before_work(cell_json, tmp_path, case, command):
    d = json.loads(json.dumps(cell_json))
    CELL_EDITS[case](d)
    f = tmp_path / "cell.json"
    f.write_text(json.dumps(d))
    before = digest(tmp_path)
    r = cli(*command, "--cell", f)
    assert "cell data" in one_line(2, r.stderr, r.returncode)
    assert digest(tmp_path) == before


# ------------------------------------------------------------------ outputs and sizes, before any work
@pytest.mark.parametrize("args", [
    ["jam", "--bc", "pbc", "--n", "4", "--plot", "{d}/cell.xyz"],
    ["jam", "--bc", "pbc", "--n", "4", "--plot", "{d}/cell"],
    ["jam", "--bc", "pbc", "--n", "4", "--plot", "{d}/file.txt/cell.png"],
    ["modes", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--plot", "{d}/m.nope"],
    ["modulus", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--plot", "{d}/file.txt/g.png"],
    ["tessellate", "--catalog", "catalog/flw/N4.json", "--id", "0", "--size", "2", "--plot", "{d}/t.bmpx"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "5", "--out", "{d}/sub"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "5", "--out", "{d}/file.txt/N4.json"],
    ["analyze", "--catalog", "catalog/fxw/N4.json", "--out", "{d}/sub"],
    ["jam", "--bc", "pbc", "--n", "1000000"],
    ["enumerate", "--bc", "pbc", "--n", "100000", "--samples", "5", "--out", "{d}/N.json"],
    ["tessellate", "--catalog", "catalog/flw/N4.json", "--id", "0", "--size", "1000"],
    # an existing file that is not the command's own document is not replaced
    ["survey", "--bc", "fxw", "--n", "4", "--samples", "1", "--out", "{d}/file.txt"],
    ["analyze", "--catalog", "catalog/fxw/N4.json", "--out", "{d}/file.txt"],
    # an empty --out is not the default path
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "1", "--out", ""],
    ["survey", "--bc", "fxw", "--n", "4", "--samples", "1", "--out", ""],
    ["analyze", "--catalog", "catalog/fxw/N4.json", "--out", ""],
    # more local workers than 8 per core: a cluster's job
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "1", "--workers", "100000", "--out", "{d}/w.json"],
    ["survey", "--bc", "fxw", "--n", "4", "--samples", "1", "--workers", "100000", "--out", "{d}/s.json"],
    # parameters outside the model's range
    ["jam", "--bc", "flw", "--n", "4", "--ratio", "1e308"],
    ["jam", "--bc", "flw", "--n", "4", "--ratio", "1e-300"],
    ["jam", "--bc", "flw", "--n", "4", "--eps-bb", "1e300"],
    ["jam", "--bc", "flw", "--n", "4", "--p-tol", "1e6"],
    ["jam", "--bc", "flw", "--n", "4", "--ftol", "1e300"],
    # sizes of work that would only run until killed
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "1", "--dps", "100000000", "--out", "{d}/d.json"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "1000000000000000", "--out", "{d}/s.json"],
    ["modulus", "--catalog", "catalog/fxw/N4.json", "--id", "1", "--method", "shear", "--shear-steps",
     "1000000000000"],
])
def test_bad_output_or_size_is_refused_before_work(tmp_path, args):
    root = Path(__file__).resolve().parents[1]
    (tmp_path / "sub").mkdir()
    (tmp_path / "file.txt").write_text("x")
    before = digest(tmp_path)
    t0 = time.time()
    r = subprocess.run([sys.executable, "-m", "enumjam", *[a.format(d=tmp_path) for a in args]],
                       capture_output=True, text=True, timeout=120, cwd=root, check=False)
    one_line(2, r.stderr, r.returncode)
    assert digest(tmp_path) == before                           # no dir.json.tmp, no lock, no log
    assert time.time() - t0 < 60


def test_catalog_folder_lists_its_catalogs(reference):
    r = cli("catalog", reference["out"].parent)
    assert r.returncode == 0, r.stderr
    assert reference["out"].name in r.stdout and str(len(reference["cat"]["packings"])) in r.stdout


# ------------------------------------------------------------------ a log replaced under a running pass
def test_a_log_replaced_by_an_older_copy_while_a_run_appends_is_restored(tmp_path):
    """A checkout or stash of a committed log replaces the file a running pass appends to by an older
    copy (a new file at the path): the pass puts its own, longer log back, and every sample is logged,
    once, in the file at the path."""
    out = tmp_path / f"N{N}.json"
    proc = popen(*ENUM, "--samples", 400, "--out", out)
    wait_for_samples(out, 5, proc)
    log = C.log_path(out)
    older = log.read_text()
    older = older[:older.rindex("\n") + 1]
    (tmp_path / "older").write_text(older)
    os.replace(tmp_path / "older", log)              # what git writes: a new file with the old content
    assert proc.poll() is None                       # the run was still appending
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0, err
    assert "restored" in err and "Traceback" not in err
    samples = [json.loads(x) for x in log.read_text().splitlines() if '"type":"sample"' in x]
    assert sorted(s["i"] for s in samples) == list(range(400))
    assert C.load(out)["samples"] == 400


META = {"bc": BC, "n": N, "ratio": 1.4, "eps_pb": 1.0, "eps_bb": 1.0, "protocol": "discover", "p_target": 1e-7,
        "seed": SEED}


@pytest.mark.parametrize("kind", ["resume", "discovery"])
@pytest.mark.parametrize("case", ["deleted", "older copy, cut mid-line", "copied over in place", "foreign"])
def test_a_log_changed_under_its_writer_loses_nothing(tmp_path, kind, case):
    """Whatever happens to the file at a log's path while a run appends to it, the run's log survives
    whole: an older state of it (deleted, or a copy cut mid-line) is put back; a rewrite in place or a
    foreign file is left as found, the run's log is kept beside it and the run stops with one line."""
    path = tmp_path / ("N4.log.jsonl" if kind == "resume" else "N4.discover.log")
    log = C.ResumeLog(path, {**META, "protocol": "paper"}) if kind == "resume" else C.DiscoverLog(path, META)

    def add(i):
        (log.add_sample(i, i, i % 3) if kind == "resume" else log.add_sample(i % 3))

    for i in range(3):
        add(i)
    log.sync()
    older = path.read_text()
    add(3)
    log.sync()
    whole = path.read_text()
    if case == "deleted":
        path.unlink()
    elif case == "older copy, cut mid-line":
        (tmp_path / "x").write_text(whole[:len(older) + 5])
        os.replace(tmp_path / "x", path)
    elif case == "copied over in place":
        (tmp_path / "x").write_text(older)
        shutil.copyfile(tmp_path / "x", path)        # same file, truncated and rewritten
    else:
        (tmp_path / "x").write_text('{"type":"meta","bc":"pbc"}\n')
        os.replace(tmp_path / "x", path)
    found = path.read_text() if path.exists() else None
    add(4)
    restores = case in ("deleted", "older copy, cut mid-line")
    if restores:
        log.sync()
    else:
        with pytest.raises(EnumjamError, match="by another file") as exc:
            log.sync()
        assert len(str(exc.value).splitlines()) == 1
    add(5)
    log.close()
    text = log.path.read_text()
    assert text.startswith(whole) and text.count("\n") == whole.count("\n") + 2
    if restores:
        assert log.path == path
    else:
        # left as found (a file rewritten in place still gets the appends made before the run noticed)
        assert log.path.name.endswith(".kept") and path.read_text().startswith(found)
        assert case != "foreign" or path.read_text() == found


@pytest.mark.parametrize("bad", [None, '{"hello": "world"}', "meta"])
def test_a_refused_resume_log_keeps_its_cut_last_line(tmp_path, bad):
    """A resume log whose last line a kill cut: accepted, the cut line is dropped (it is redone); refused
    (a foreign line, or another run's meta line), the file is left byte for byte, cut line included."""
    path = tmp_path / "N4.log.jsonl"
    meta = {**META, "protocol": "paper"}
    log = C.ResumeLog(path, meta)
    for i in range(3):
        log.add_sample(i, i, i % 2)
    log.close()
    lines = path.read_text().splitlines()
    if bad == "meta":
        lines[0] = json.dumps({"type": "meta", **meta, "seed": 12345})
    elif bad is not None:
        lines.insert(2, bad)
    path.write_text("\n".join(lines) + '\n{"type":"sample","i":3,"se')
    before = path.read_bytes()
    if bad is None:
        log = C.ResumeLog(path, meta)
        log.close()
        assert sorted(log.samples) == [0, 1, 2] and path.read_text() == "\n".join(lines) + "\n"
    else:
        with pytest.raises(EnumjamError):
            C.ResumeLog(path, meta)
        assert path.read_bytes() == before
