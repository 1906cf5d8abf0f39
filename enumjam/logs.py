"""The resume logs beside a catalog file: append-only, fsynced, read back on resume.

- ``N<n>.log.jsonl`` (`ResumeLog`): a meta line, then one line per finished sample ``{"i", "seed",
  "class"}`` (class -1 rejected, -2 failed) and one per new class with its full entry; the catalog is
  rebuilt from it (`enumjam.catalog.build`).  A class whose entry failed verification can get a later
  ``verdict`` line (`enumjam.entries.reverify`): verified after all, repaired ``into`` another class
  (its samples count there), or ``rejected`` as not a packing (its samples count as rejected); the entry
  line itself is never rewritten.
- ``N<n>.discover.log`` (`DiscoverLog`): a discovery pass, a JSON meta line (with the sampler's
  ``discover_version``) and then only the class of sample i on line i + 2.
- ``N<n>.discover-v<k>.log`` (`archived_discovery`): an earlier sampler version's discovery log, kept
  beside the file for a pass of the current one; its packings stay in the catalog.
A line cut by an interrupt is dropped and redone; a line that is not this run's is refused.
"""
from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

from .errors import EnumjamError


def log_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.stem + ".log.jsonl")


def discover_runs_path(out) -> Path:
    """The run record of a discovery pass beside catalog ``out``: one JSON line per part of it
    (`catalog/generate.py`)."""
    out = Path(out)
    return out.with_name(out.stem + ".discover.runs.jsonl")


RUN_OPTIONS = ("bc", "n", "ratio", "eps_pb", "eps_bb", "protocol", "p_target", "seed")


def check_meta(rec: dict, meta: dict, what: str, keys=RUN_OPTIONS,
               hint: str = "choose another --out or the same options") -> None:
    """Refuse (one line) a log whose meta line ``rec`` was written with other run options than ``meta``."""
    for key in keys:
        if rec.get(key) != meta.get(key):
            raise EnumjamError(f"{what} was written with {key}={rec.get(key)!r}, not {meta.get(key)!r}: {hint}")


def _write_synced(path: Path, text: str, replace: Path | None = None):
    """Write ``text`` to ``path`` and fsync it; then rename it over ``replace`` if given (atomic)."""
    with open(path, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    if replace is not None:
        os.replace(path, replace)


class _AppendOnly:
    """An append-only log file ``self.fh``, kept open for a run: flushed and fsynced on `sync`.

    A run appends through its open file, and keeps what the file holds in memory too.  If the file at
    ``path`` is replaced meanwhile (a version-control checkout or stash of a committed log, a deletion)
    the appends would go to a file no longer reachable by name; if it is rewritten in place (a copy over
    it) they would land after foreign text.  `sync` notices either (the path no longer names the open
    file, or the file's size is not what this run wrote) and, when a replacing file is an older state of
    this log (a prefix of it), puts this run's log back; anything else is left as found, this run's log
    is written beside it as ``<name>.<pid>.kept`` (or in the temporary folder when that fails) and the run
    stops (one line)."""

    def _open(self):
        self.fh = open(self.path, "a")  # noqa: SIM115 - open for the whole run, closed by close()
        text = self.path.read_text()
        self._mirror, self._written = [text], len(text.encode())

    def _write(self, text: str):
        self.fh.write(text)
        self._mirror.append(text)
        self._written += len(text.encode())

    def sync(self):
        self.fh.flush()
        os.fsync(self.fh.fileno())
        self._mirror = ["".join(self._mirror)]
        self._check_replaced()

    def _check_replaced(self):
        mine = os.fstat(self.fh.fileno())
        try:
            there = os.stat(self.path)
            same = (there.st_ino, there.st_dev) == (mine.st_ino, mine.st_dev)
        except OSError:
            there, same = None, False
        if same and mine.st_size == self._written:
            return
        ours = self._mirror[0]
        theirs = None
        if not same:                     # replaced by another file (or removed): is it an older copy of ours?
            try:
                theirs = self.path.read_text() if there is not None else ""
            except (OSError, UnicodeDecodeError):
                theirs = None
        if theirs is not None and ours.startswith(theirs):
            try:
                _write_synced(self.path.with_name(self.path.name + f".{os.getpid()}.tmp"), ours, replace=self.path)
            except OSError:
                pass                     # the folder is gone or read-only: keep it elsewhere, below
            else:
                self.fh.close()
                self._open()
                print(f"enumjam: {self.path} was replaced by an older copy of itself while this run appended "
                      f"to it; this run's log is restored ({ours.count(chr(10))} lines)", file=sys.stderr)
                return
        path = self.path
        for kept in (path.with_name(path.name + f".{os.getpid()}.kept"),
                     Path(tempfile.gettempdir()) / f"{path.name}.{os.getpid()}.kept"):
            try:
                _write_synced(kept, ours)
                break
            except OSError:
                continue
        else:
            raise EnumjamError(f"{path} was replaced while this run appended to it, and its log could not be "
                               f"written anywhere else: the run stops with its log open")
        self.fh.close()
        self.path = kept                 # later syncs and the close act on the kept copy
        self._open()
        raise EnumjamError(f"{path} was {'rewritten' if same else 'replaced'} by another file while this run "
                           f"appended to it: left as found; this run's log is kept as {kept}")

    def close(self):
        try:
            self.sync()
        finally:
            self.fh.close()


class ResumeLog(_AppendOnly):
    """Append-only JSON-lines log of finished samples and new classes (flushed line by line)."""

    def __init__(self, path, meta: dict):
        self.path = Path(path)
        self.samples: dict = {}
        self.classes: list = []
        self.meta = meta
        if self.path.exists():
            self._read()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._open()
        if new:
            self._append({"type": "meta", **meta})

    def _read(self):
        from .catalog import _entry_problem, _is_int  # the entry schema (catalog imports this module)
        from .io import drop_cut_line, jsonl_lines

        seen_meta = False
        for ln, rec in jsonl_lines(self.path, "resume log", repair=False, hint=""):
            kind = rec.get("type") if isinstance(rec, dict) else None
            if kind == "meta" and not seen_meta:
                seen_meta = True
                check_meta(rec, self.meta, f"resume log {self.path}")
            elif kind == "class" and seen_meta and isinstance(rec.get("entry"), dict):
                e = rec["entry"]
                problem = _entry_problem(e)
                if problem:
                    raise EnumjamError(f"resume log {self.path} line {ln}: {problem}")
                if any(c["id"] == e["id"] for c in self.classes):
                    raise EnumjamError(f"resume log {self.path} line {ln}: class {e['id']} logged twice")
                self.classes.append(e)
            elif kind == "verdict" and seen_meta and _is_int(rec.get("id")) and isinstance(rec.get("reason"), str):
                problem = verdict_problem(rec, self.classes)
                if problem:
                    raise EnumjamError(f"resume log {self.path} line {ln}: {problem}")
                apply_verdict(next(c for c in self.classes if c["id"] == rec["id"]), rec)
            elif kind == "sample" and seen_meta and _is_int(rec.get("i")) and _is_int(rec.get("class")) \
                    and _is_int(rec.get("seed")) \
                    and rec["i"] >= 0 and rec["class"] >= -2:
                i = rec["i"]
                if i in self.samples and self.samples[i]["class"] != rec["class"]:
                    raise EnumjamError(f"resume log {self.path} line {ln}: sample {i} logged twice "
                                       f"with different classes (two writers?)")
                self.samples[i] = rec
            else:
                raise EnumjamError(f"resume log {self.path} line {ln} is not an enumjam log line "
                                   f"(a foreign or hand-edited line): {json.dumps(rec)[:60]!r}")
        drop_cut_line(self.path)        # a line cut by an interrupt, once the rest is accepted: redone

    def _append(self, rec):
        self._write(json.dumps(rec, separators=(",", ":")) + "\n")
        self.fh.flush()

    def add_class(self, entry: dict):
        self.classes.append(entry)
        self._append({"type": "class", "entry": entry})

    def add_verdict(self, rec: dict):
        """Append a verdict on a logged class (`enumjam.entries.reverify`) and apply it."""
        rec = {"type": "verdict", **{k: v for k, v in rec.items() if k != "type"}}
        problem = verdict_problem(rec, self.classes)
        if problem:
            raise EnumjamError(f"resume log {self.path}: refused {problem}")
        e = next(c for c in self.classes if c["id"] == rec["id"])
        apply_verdict(e, rec)
        self._append(rec)

    def add_sample(self, i: int, seed: int, cls: int):
        rec = {"type": "sample", "i": i, "seed": seed, "class": cls}
        self.samples[i] = rec
        self._append(rec)



def verdict_problem(rec: dict, classes: list) -> str | None:
    """Why a verdict line cannot apply to the logged ``classes``, or None.  A verdict names a logged class
    that has none yet and is exactly one of: ``rejected`` true, ``into`` a logged class that is itself
    neither rejected nor repaired (and not the class), or ``verified`` true or false."""
    from .catalog import _is_int

    e = next((c for c in classes if c["id"] == rec["id"]), None)
    if e is None:
        return f"a verdict on class {rec['id']}, which is not logged before it"
    if "verdict" in e:
        return f"a second verdict on class {rec['id']} (a class has one)"
    kinds = [k for k in ("rejected", "into", "verified") if rec.get(k) is not None]
    if len(kinds) != 1:
        return f"a verdict on class {rec['id']} that is not exactly one of rejected, into, verified"
    if kinds == ["rejected"] and rec["rejected"] is not True:
        return f"a verdict on class {rec['id']} with rejected = {rec['rejected']!r} (only true is a verdict)"
    if kinds == ["verified"] and not isinstance(rec["verified"], bool):
        return f"a verdict on class {rec['id']} with verified = {rec['verified']!r} (true or false)"
    if kinds == ["into"]:
        j = rec["into"]
        target = next((c for c in classes if c["id"] == j), None) if _is_int(j) else None
        if target is None or j == rec["id"] or target.get("rejected") or "repaired_into" in target:
            return f"a verdict repairing class {rec['id']} into {j!r}, which is not a logged packing class"
    return None


def apply_verdict(entry: dict, rec: dict) -> None:
    """A verdict line on a class entry: ``into`` J (repaired: a sample of another class, J), ``rejected``
    (not a packing: its samples count as rejected) or ``verified`` (true or false), with its ``reason``
    (kept as ``verdict``: a class has one); the entry keeps its original fields."""
    entry["verdict"] = rec["reason"]
    if rec.get("rejected"):
        entry["rejected"] = True
        entry["verified"] = False
    elif rec.get("into") is not None:
        entry["repaired_into"] = int(rec["into"])
        entry["verified"] = False
    else:
        entry["verified"] = bool(rec.get("verified"))
    entry["verify_reason"] = rec["reason"]


def discover_log_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.stem + ".discover.log")


class DiscoverLog(_AppendOnly):
    """The compact resume log of a discovery pass: a JSON meta line, then the class of sample i
    (-1 rejected, -2 failed) alone on line i + 2.  Samples are finished strictly in order, so the line
    number is the sample index; a line cut by an interrupt is dropped and redone."""

    def __init__(self, path, meta: dict):
        self.path = Path(path)
        self.meta = meta
        self.classes: list = []
        self.version = meta.get("discover_version", 1)
        self.upgrade_from = None     # the base version of a log this pass upgrades (`upgrade`)
        if self.path.exists() and self.path.stat().st_size:
            self._read()
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(json.dumps({"type": "meta", **meta}, separators=(",", ":")) + "\n")
        self._open()

    def _read(self):
        text = self.path.read_text()
        lines = text.split("\n")
        if not text.endswith("\n"):                  # cut by an interrupt: drop it
            self.path.write_text("".join(ln + "\n" for ln in lines[:-1]))
        lines = [ln for ln in lines[:-1] if ln]
        rec = json.loads(lines[0])
        check_meta(rec, self.meta, f"discovery log {self.path}")
        have, want = rec.get("discover_version", 1), self.meta.get("discover_version", 1)
        from .discover import SAMPLERS
        if have != want and SAMPLERS.get(self.meta["bc"], {}).get(want, {}).get("extends") == have:
            self.upgrade_from = self.version = have       # accepted lines kept, lost ones retaken
        elif have != want:
            raise EnumjamError(f"discovery log {self.path} was written by version {have} of the {self.meta['bc']} "
                               f"discovery protocol, not {want} (another sampler): rename it "
                               f"{self.path.name.replace('.discover.log', f'.discover-v{have}.log')} (its packings "
                               f"stay in the catalog) to start a discovery pass of version {want}, or resume it with "
                               f"--discover-version {have}")
        self.classes = _class_lines(lines[1:], f"discovery log {self.path}")

    def add_sample(self, cls: int):
        if self.upgrade_from is not None:
            raise RuntimeError("a log being upgraded gets no new samples before `upgrade`")
        self.classes.append(int(cls))
        self._write(f"{int(cls)}\n")

    def lost(self) -> list:
        """The sample indices whose line is lost (-1 rejected, -2 failed)."""
        return [i for i, c in enumerate(self.classes) if c < 0]

    def upgrade(self, retaken: dict, backup) -> Path:
        """Make a log of the base version ``upgrade_from`` a log of this pass's version: every accepted
        line is kept, the lost line of sample i becomes ``retaken[i]`` (the extending version's fallback,
        `enumjam.discover.sample`); the meta line records ``upgraded_from`` and how many lines were
        retaken.  The old log is first saved by ``backup`` (a path -> path function, the caller's backup
        rule; the sampling pass copies it), then the new one written and swapped in atomically.  Returns
        the backup's path."""
        if sorted(retaken) != self.lost():
            raise ValueError("an upgrade retakes every lost line and only those")
        self.sync()
        classes = [retaken.get(i, c) for i, c in enumerate(self.classes)]
        head = json.loads(self.path.read_text().split("\n", 1)[0])
        head.update(discover_version=self.meta.get("discover_version", 1), upgraded_from=self.upgrade_from,
                    retaken=len(retaken))
        text = json.dumps(head, separators=(",", ":")) + "\n" + "".join(f"{c}\n" for c in classes)
        self.fh.close()
        saved = backup(self.path)
        _write_synced(self.path.with_name(self.path.name + f".{os.getpid()}.tmp"), text, replace=self.path)
        self.classes = classes
        self.version = head["discover_version"]
        self.upgrade_from = None
        self._open()
        return saved


def discovery_classes(path, meta: dict) -> tuple:
    """(class per sample, sampler version) of the discovery log at ``path``, read only (a line cut by an
    interrupt is left out here and dropped by the next pass that resumes it); (None, None) when there is
    no log.  A log written for other run options (another catalog's) is refused in one line.  A paper
    pass over a catalog with a discovery pass keeps that pass's counts with it."""
    path = Path(path)
    if not path.exists() or not path.stat().st_size:
        return None, None
    lines = path.read_text().split("\n")
    try:
        rec = json.loads(lines[0])
    except json.JSONDecodeError:
        raise EnumjamError(f"discovery log {path} is corrupt (its first line is not its meta line)") from None
    # its protocol is "discover" whichever pass reads it
    check_meta(rec, meta, f"discovery log {path}", [k for k in RUN_OPTIONS if k != "protocol"],
               "it is another catalog's; move it away or choose another --out")
    return _class_lines([ln for ln in lines[1:-1] if ln], f"discovery log {path}"), rec.get("discover_version", 1)


def _class_lines(lines, what: str) -> list:
    """The class ids of a discovery log's sample lines (one integer a line)."""
    try:
        return [int(ln) for ln in lines if ln]
    except ValueError:
        raise EnumjamError(f"{what} is corrupt (a line is not a class id)") from None


def archived_discovery_paths(out) -> list:
    """The logs of earlier discovery passes kept beside the catalog, ``<stem>.discover-v<k>.log``."""
    out = Path(out)
    return sorted(out.parent.glob(out.stem + ".discover-v*.log"))


def archived_discovery(out) -> dict:
    """The class per sample of earlier discovery passes (`archived_discovery_paths`: the log of another
    version of the discovery sampler, moved aside for a pass of the current one): {"v<k>": [class, ...]}.
    Their packings stay in the catalog."""
    stem = Path(out).stem
    return {p.name[len(stem) + len(".discover-"):-len(".log")]:
            _class_lines(p.read_text().split("\n")[1:], f"archived discovery log {p}")
            for p in archived_discovery_paths(out)}
