"""Safe catalog writers: one writer per catalog, SIGTERM as an interrupt, and no file replaced by accident.

- `CatalogLock`: an exclusive ``fcntl.flock`` on ``<out>.lock`` held while a run writes ``<out>`` and its
  resume log.  A second writer is refused with one line naming the holder (pid, host, start time).  The
  kernel drops the lock when the holder dies (kill -9 included), so a lock is never stale.  Readers need
  no lock: the catalog is only ever replaced atomically (`enumjam.catalog.atomic_write_json`).
- `install_signal_handlers`: SIGTERM (what ``timeout`` and cluster schedulers send) raises `Terminated`,
  a KeyboardInterrupt, so every ``finally`` that saves on Ctrl-C saves on SIGTERM too.  Forked worker
  processes ignore both signals: the main process shuts them down after saving.
- `prepare_target`: before a run writes ``--out``, refuse a file that is not this run's catalog (another
  boundary, N or parameter; unreadable, truncated, inconsistent; a catalog without its resume log, which
  a run would recompute from sample 0 and replace) and a ``--samples`` smaller than what is recorded.
  ``force=True`` moves the old files aside to ``<name>.bak-<UTC time>`` and starts afresh.
- `guarded`: the decorator that puts the three around `enumjam.sampling.enumerate_packings`.

Exit codes of the command line (see docs/reliability.md): 2 bad input or a refused file, 130 SIGINT,
143 SIGTERM, 75 a run that lost its workers or its dask scheduler (finished samples saved; rerun to resume).
"""
from __future__ import annotations

import contextlib
import datetime
import fcntl
import functools
import inspect
import json
import os
import shutil
import signal
import socket
from pathlib import Path

from .errors import EnumjamError
from .logs import RUN_OPTIONS as RUN_KEYS  # the options a catalog's files must share

# the parameters that make two runs the same run (a resume must agree on every one)
EXIT_LOST_WORKERS = 75          # EX_TEMPFAIL: try again (the run resumes)


class Terminated(KeyboardInterrupt):
    """Raised in the main process by SIGTERM; handled like Ctrl-C, exit status 143."""


class RunAborted(EnumjamError):
    """The run lost its workers or scheduler; finished samples are saved."""

    exit_code = EXIT_LOST_WORKERS


def install_signal_handlers() -> None:
    """SIGINT -> KeyboardInterrupt, SIGTERM -> Terminated, in this process only (forks ignore both)."""
    main = os.getpid()

    def on_int(signum, frame):
        if os.getpid() == main:
            raise KeyboardInterrupt

    def on_term(signum, frame):
        if os.getpid() == main:
            raise Terminated

    signal.signal(signal.SIGINT, on_int)
    signal.signal(signal.SIGTERM, on_term)


@contextlib.contextmanager
def _sigterm_saves():
    """While a catalog is written from Python (no CLI handlers installed), SIGTERM raises `Terminated`
    so that the writer saves; the previous handler is restored afterwards."""
    import threading

    mine = threading.current_thread() is threading.main_thread() \
        and signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None)
    if mine:
        main = os.getpid()

        def on_term(signum, frame):
            if os.getpid() == main:
                raise Terminated

        signal.signal(signal.SIGTERM, on_term)
    try:
        yield
    finally:
        if mine:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextlib.contextmanager
def signals_deferred():
    """Hold SIGINT and SIGTERM back while a short piece of bookkeeping runs (a run record written whole
    or not at all), then deliver the first that came to the handler in place before, which raises as it
    would have (`install_signal_handlers`).  Handlers are swapped at the Python level: a blocked signal
    mask would let the signal reach another thread.  In the main thread only; elsewhere a no-op."""
    import threading

    sigs = [s for s in (signal.SIGINT, signal.SIGTERM) if signal.getsignal(s) is not None]
    if threading.current_thread() is not threading.main_thread() or not sigs:
        yield
        return
    held = []
    old = {s: signal.signal(s, lambda signum, frame: held.append(signum)) for s in sigs}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if held:
            signal.raise_signal(held[0])


def lock_path(out) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".lock")


def _holder(path: Path, wait: float = 2.0) -> str:
    """Who holds the lock: the holder writes its identity right after taking the lock, so an empty
    file is read again for up to ``wait`` seconds before it is reported as a run just starting."""
    import time

    deadline = time.monotonic() + wait
    while True:
        try:
            h = json.loads(path.read_text() or "{}")
        except (OSError, ValueError):
            h = {}
        if h or time.monotonic() > deadline:
            break
        time.sleep(0.02)
    if not h:
        return "another run that is just starting"
    return f"pid {h.get('pid')} on {h.get('host')} since {h.get('since')}"


class CatalogLock:
    """Exclusive lock on a catalog and its log (``<out>.lock``); the file holds the holder's identity."""

    def __init__(self, out):
        self.out = Path(out)
        self.path = lock_path(out)
        self.fd = None

    def acquire(self):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise EnumjamError(f"{self.out} is being written by {_holder(self.path)}: wait for that run to "
                                   f"finish or choose another --out") from None
            try:     # the previous holder may have unlinked the file between our open and our flock
                same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        since = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
        os.ftruncate(fd, 0)
        os.write(fd, json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "since": since}).encode())
        os.fsync(fd)
        self.fd = fd
        return self

    def release(self):
        if self.fd is None:
            return
        try:
            os.unlink(self.path)       # while still holding it: a waiting opener retries (inode check)
        except FileNotFoundError:
            pass
        fcntl.flock(self.fd, fcntl.LOCK_UN)     # forked workers share the descriptor: unlock explicitly
        os.close(self.fd)
        self.fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
        return False


def _backup(path: Path, move: bool = True) -> Path:
    """Move (or copy) ``path`` to ``<name>.bak-<UTC time>``; returns the backup's path."""
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y%m%dT%H%M%S")
    dest = path.with_name(f"{path.name}.bak-{stamp}")
    k = 1
    while dest.exists():
        dest = path.with_name(f"{path.name}.bak-{stamp}-{k}")
        k += 1
    if move:
        shutil.move(str(path), str(dest))
    else:
        shutil.copy2(path, dest)
    return dest


def _log_state(log: Path):
    """(meta or None, largest finished sample index or -1, problem or None) of a resume log, read only
    (a cut last line is left for the resume to drop)."""
    from .io import jsonl_lines

    meta, top = None, -1
    try:
        lines = jsonl_lines(log, "its resume log", repair=False, hint="")
    except EnumjamError as exc:
        return None, -1, str(exc)
    for k, rec in lines:
        if not isinstance(rec, dict):
            return meta, top, f"its resume log {log} has a foreign line {k}"
        if rec.get("type") == "meta" and meta is None:
            meta = rec
        elif rec.get("type") == "sample" and isinstance(rec.get("i"), int):
            top = max(top, rec["i"])
    return meta, top, None


def prepare_target(out, meta: dict, samples: int, force: bool = False, requested: int | None = None) -> list:
    """Refuse (EnumjamError) or, with ``force``, move aside what a run onto ``out`` would destroy.

    ``requested`` (a rebuild of a discovery pass cut inside a chunk, `enumjam.sampling.enumerate_packings`)
    lets the file's recorded request exceed ``samples``; the logs are still never cut below ``samples``.
    Call with the `CatalogLock` held.  Returns the backups made.  Removes an interrupted writer's
    temporary file (``<out>.tmp``): the catalog beside it is intact, the temporary is a partial copy."""
    from . import catalog as C
    from .validate import check_output

    out = Path(out)
    check_output(out, "--out")
    log = C.log_path(out)
    # a discovery pass extends the paper pass of ``out``: the catalog and its main log carry the paper
    # protocol, the discovery samples are counted in <out>.discover.log
    discovering = meta.get("protocol") == "discover"
    cmeta = {**meta, "protocol": "paper"} if discovering else meta
    problems = []
    if out.exists():
        try:
            cat = C.load(out)
        except EnumjamError as exc:
            problems.append(str(exc))
        else:
            diff = [k for k in RUN_KEYS if cat.get(k) != cmeta.get(k)]
            done = cat.get("discover_samples_requested", 0) if discovering else cat["samples"]
            dmissing = discovering and done and not C.discover_log_path(out).exists()
            if dmissing and C.archived_discovery_paths(out):
                done = 0        # the discovery log was archived for a pass of a new sampler version
                dmissing = False
            if diff:
                problems.append("it is the catalog of another run (" + ", ".join(
                    f"{k}={cat.get(k)!r}, not {cmeta.get(k)!r}" for k in diff) + ")")
            elif not log.exists():
                problems.append(f"its resume log {log.name} is missing, so this run would recompute it from "
                                f"sample 0 and replace it")
            elif dmissing:
                problems.append(f"its discovery log {C.discover_log_path(out).name} is missing, so this run "
                                f"would recount the discovery pass from sample 0 and replace its counts")
            elif done > max(samples, requested or 0):     # a rebuild keeps the request of a cut pass
                problems.append(f"it records {done} {'discovery ' if discovering else ''}samples, more than "
                                f"--samples {samples} (a catalog is extended, never shrunk)")
    # discovery logs and run records beside it belong to its resume log's classes (they name class ids)
    beside = [C.discover_log_path(out), *C.archived_discovery_paths(out), C.discover_runs_path(out)]
    strays = [p.name for p in beside if p.exists()]
    if strays and not log.exists() and not problems:
        problems.append(f"{strays[0]} lies beside it without the resume log {log.name} whose class ids it counts")
    if log.exists() and not problems:
        lmeta, top, bad = _log_state(log)
        if discovering:
            dlog = C.discover_log_path(out)
            top = (sum(1 for _ in open(dlog)) - 2) if dlog.exists() else -1
        if bad:
            problems.append(bad)
        elif lmeta is not None and any(lmeta.get(k) != cmeta.get(k) for k in RUN_KEYS):
            k = next(k for k in RUN_KEYS if lmeta.get(k) != cmeta.get(k))
            problems.append(f"its resume log {log.name} was written with {k}={lmeta.get(k)!r}, not {cmeta.get(k)!r}")
        elif top >= samples:
            problems.append(f"its resume log records sample {top}, beyond --samples {samples} "
                            f"(a catalog is extended, never shrunk)")
    backups = []
    if problems:
        if not force:
            raise EnumjamError(f"refusing to write {out}: {problems[0]}; choose another --out, or use --force "
                               f"to start afresh (the old files are kept as backups)")
        # the catalog with every log and record beside it: a fresh run must not inherit another's passes
        for p in (out, log, *beside):
            if p.exists():
                backups.append(_backup(p))
    tmp = out.with_name(out.name + ".tmp")
    if tmp.is_file():
        tmp.unlink()
    return backups


def _lost_worker_errors() -> tuple:
    from concurrent.futures import CancelledError
    from concurrent.futures.process import BrokenProcessPool

    errs = [BrokenProcessPool, CancelledError, TimeoutError, ConnectionError, EOFError]
    try:
        from distributed.comm.core import CommClosedError
        errs.append(CommClosedError)
    except ImportError:
        pass
    try:
        from distributed.client import FutureCancelledError
        errs.append(FutureCancelledError)
    except ImportError:
        pass
    return tuple(errs)


def finish_pending_classes(out, samples: int, budget: float = 20.0) -> int:
    """After an interrupt: compute, in this process, the entries of classes whose first sample is logged
    but whose entry was still in flight (cancelled with the workers), so that the saved catalog counts
    every finished sample.  Stops after ``budget`` seconds (SIGKILL follows SIGTERM on clusters); what is
    left is redone by the next run.  Returns the number of entries added."""
    import time

    from . import catalog as C
    from .sampling import new_entry, process_sample

    log_file = C.log_path(out)
    try:
        meta = json.loads(log_file.read_text().splitlines()[0])
    except (OSError, ValueError, IndexError):
        return 0
    meta.pop("type", None)
    log = C.ResumeLog(log_file, meta)
    known = {e["id"] for e in log.classes}
    first = {}
    for i in sorted(log.samples):
        c = log.samples[i]["class"]
        if c >= 0 and c not in known:
            first.setdefault(c, log.samples[i]["seed"])
    t0, added = time.monotonic(), 0
    try:
        for pid, seed in sorted(first.items()):
            if time.monotonic() - t0 > budget:
                break
            res = process_sample(meta["bc"], meta["n"], meta["ratio"], seed, meta["eps_pb"], meta["eps_bb"],
                                 meta["protocol"], meta["p_target"])
            log.add_class(new_entry(pid, res, meta["p_target"], meta["dps"]))
            added += 1
        if added:
            log.sync()
            if not C.discover_log_path(out).exists():   # a discovery pass: its next run rebuilds the file
                C.atomic_write_json(out, C.build(meta, log.classes, log.samples, samples,
                                                 archived=C.archived_discovery(out)))
    finally:
        log.close()
    return added


def guarded(fn):
    """Wrap a catalog writer ``fn(bc, n, samples, out, ..., seed=, dps=, workers=)``: validate its
    arguments, hold the `CatalogLock`, `prepare_target`, and turn a lost worker or scheduler into a
    one-line `RunAborted` (the writer's own ``finally`` has saved every finished sample).  Adds the
    keyword ``force`` (see `prepare_target`)."""
    sig = inspect.signature(fn)

    @functools.wraps(fn)
    def wrapper(*args, force: bool = False, **kwargs):
        from .validate import check_enumerate_args, check_output

        b = sig.bind(*args, **kwargs)
        b.apply_defaults()
        a = b.arguments
        check_enumerate_args(a, force)
        check_output(a["out"], "--out")           # before the lock file is made beside it
        meta = {k: a[k] for k in RUN_KEYS}
        with CatalogLock(a["out"]), _sigterm_saves():
            prepare_target(a["out"], meta, a["samples"], force=force, requested=a.get("requested"))
            try:
                return fn(*b.args, **b.kwargs)
            except KeyboardInterrupt:
                finish_pending_classes(a["out"], a["samples"])
                raise
            except _lost_worker_errors() as exc:
                finish_pending_classes(a["out"], a["samples"])
                where = f"the dask scheduler {a.get('scheduler')}" if a.get("scheduler") else "a worker process"
                raise RunAborted(f"the run lost {where} ({type(exc).__name__}); every finished sample is saved "
                                 f"in {a['out']}: run the same command again to resume") from None

    return wrapper
