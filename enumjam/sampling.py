"""Exhaustive sampling: seeded jamming tasks on one process, a local pool or a dask scheduler.

Sample i of a run with base seed K jams the cell of seed ``K * 1_000_000 + i`` (so
`enumjam jam --seed <seed>` reproduces any sample).  Workers compute `process_sample` (jam, contact
analysis, stability test, float64 refinement, contact graph): a pure function of the seed.  The main
process consumes the results strictly in sample order, so serial, local-parallel and dask runs give the
same catalog: a sample whose graph and phi_J match a known class only adds to its count; a new class gets
its id at once and its expensive entry (mpmath refinement at the target pressure, phi_J to ``dps``
digits, canonical orientation: `new_entry`) is computed as a task of its own on the same workers.  An
interrupt can leave a class without its entry; a resumed run recomputes it from its first sample.
"""
from __future__ import annotations

import collections
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from . import catalog as C
from .classify import (
    PHI_RTOL,
    contact_graph,
    graph_edges,
    graph_from_edges,
    graph_hash,
    same_graph,
)
from .entries import new_entry, reverify, with_margins
from .errors import EnumjamError
from .guard import guarded

SEED_STRIDE = 1_000_000


def sample_seed(base: int, i: int) -> int:
    return base * SEED_STRIDE + i


KEY_RTOL = 1e-8      # bucket of phi(p_t) in the exact-key cache of a discovery pass
HYPO_RTOL = 1e-6     # phi_J tolerance between hypostatic samples (their float64 phi_J is good to ~1e-7)


def process_sample(bc, n, ratio, seed, eps_pb, eps_bb, protocol, p_target, version=None, lost=False) -> dict:
    """Jam one seeded cell and describe it (cheap, per sample; runs on workers); ``version``: the
    discovery sampler's (None: the current one); ``lost``: only its fallback (`enumjam.discover.sample`).

    A discovery sample is described lazily: jam, contact analysis and the exact key (`quick_key`) only;
    the float64 refinement and phi_J (`describe`) run only when the key is not known yet."""
    from .contacts import analyze
    from .io import cell_to_dict
    from .protocols import jam

    if protocol == "discover":          # discovery restarts from an unstable end state (see its doc)
        from .discover import VERSION, sample
        res, net, _ = sample(bc, n, ratio, seed, p_target, eps_pb, eps_bb, version=version, lost=lost)
    else:
        res = jam(bc, n, ratio, seed, p_target, eps_pb, eps_bb, protocol)
        net = analyze(res.cell) if res.ok else None
    if not res.ok:
        return {"seed": seed, "status": "failed", "reason": res.status}
    if not net.stable:
        return {"seed": seed, "status": "rejected"}
    dv = {"discover_version": VERSION[bc] if version is None else version} if protocol == "discover" else {}
    out = {"seed": seed, "protocol": protocol, **dv,
           "status": "ok", "n_contacts": net.n_contacts,
           "n_rattlers": net.n_rattlers, "rattlers": net.rattlers, "n_dof": net.n_dof,
           "stability": net.stability, "cell": cell_to_dict(res.cell), "net": net}
    if protocol == "discover":
        out["key"] = quick_key(res.cell, net)
        return out
    return describe(out, p_target, res.cell)


def process_lost_sample(bc, n, ratio, seed, eps_pb, eps_bb, protocol, p_target, version=None) -> dict:
    """`process_sample` of a discovery seed its sampler's base version lost: the fallback only (the
    retaken lines of an upgraded discovery log, `enumjam.logs.DiscoverLog.upgrade`)."""
    return process_sample(bc, n, ratio, seed, eps_pb, eps_bb, protocol, p_target, version, lost=True)


def describe(res: dict, p_target: float, cell=None) -> dict:
    """The per-sample description used by the classifier: float64 refinement at p_t (network held),
    phi_J (Richardson, `refine.phi_j_float`) and the contact graph.  Fills ``res`` in place."""
    from .io import cell_from_dict
    from .refine import phi_j_float, refine

    cell = cell_from_dict(res["cell"]) if cell is None else cell
    net = res["net"]
    rf = refine(cell, p_target, net=net)
    G = contact_graph(rf.cell, net)
    res.update({"phi_at_target": float(rf.phi), "phi_J": float(phi_j_float(rf.cell, p_target, net=net)),
                "edges": graph_edges(G), "labels": [G.nodes[j]["label"] for j in range(cell.n)]})
    return res


def quick_key(cell, net) -> tuple:
    """An exact dictionary key of a sample, cheap enough for every sample: a two-round
    Weisfeiler-Lehman signature of the labelled contact graph (pure Python, no networkx) and
    phi(p_t) of the jammed state rounded to ``KEY_RTOL`` (for isostatic and hyperstatic packings
    phi(p_t) is fixed to ~4e-11 by the pressure band).  A key maps to the class its first sample was
    classified as by the full test (graph isomorphism and phi_J); a sample whose key is new takes the
    full test.  Keys are never compared approximately, so a bucket edge only costs a full test."""
    import math

    lab = {j: ("S" if cell.radii[j] <= cell.radii.min() * (1 + 1e-9) else "L") for j in range(cell.n)}
    rat = set(net.rattlers)
    nodes = {j: lab[j] + ("r" if j in rat else "") for j in range(cell.n)}
    adj = collections.defaultdict(collections.Counter)
    for j, k, *_ in net.pp:
        adj[j][("pp", k)] += 1
        if j != k:
            adj[k][("pp", j)] += 1
    for j, wall, kind, _ in net.pb:
        w = f"w{wall}"
        nodes[w] = "wall"
        adj[j][("corner" if kind else "pb", w)] += 1
        adj[w][("corner" if kind else "pb", j)] += 1
    sig = dict(nodes)
    for _ in range(2):
        sig = {u: (sig[u], tuple(sorted((kind, m, sig.get(v, "wall")) for (kind, v), m in adj[u].items())))
               for u in sig}
    phi = cell.phi()
    return (tuple(sorted(map(repr, sig.values()))), round(math.log(phi) / KEY_RTOL))


def reverify_classes(log, meta) -> int:
    """Give every logged class that failed verification and has no verdict yet its verdict
    (`enumjam.entries.reverify`: verified under the current rule, repaired into the class it is, or rejected),
    appended to the log.  Deterministic, so resumed and fresh runs agree.  Returns how many."""
    added = 0
    for e in list(log.classes):
        if e.get("verified", True) or "verdict" in e:
            continue
        good = [c for c in log.classes if c.get("verified", True) and "repaired_into" not in c]
        v = reverify(e, meta, good)
        if v is not None:
            log.add_verdict(v)
            added += 1
    return added


class Classifier:
    """Known classes, looked up by graph hash, then phi_J, then isomorphism."""

    def __init__(self, entries: list):
        self.by_hash = collections.defaultdict(list)
        self.next_id = 0
        for e in entries:
            self.add(e)

    def add(self, e: dict):
        self._add(e["id"], e["labels"], e["graph"], len(e["vertices"]) > 0, float(e["phi_J_float"]))

    def add_result(self, res: dict) -> int:
        """Register a sample of a new class (before its entry is computed); returns its id."""
        pid = self.next_id
        self._add(pid, res["labels"], res["edges"], len(res["cell"]["vertices"]) > 0, res["phi_J"])
        return pid

    def _add(self, pid, labels, edges, walled, phi):
        G = graph_from_edges(len(labels), labels, edges, walled)
        self.by_hash[graph_hash(G)].append((pid, phi, G))
        self.next_id = max(self.next_id, pid + 1)

    def match(self, res: dict):
        """The class of a described sample: same graph hash, phi_J within PHI_RTOL (HYPO_RTOL between
        hypostatic packings: a quartic mode leaves phi(p_t), hence the float64 phi_J, a little free),
        isomorphic graphs."""
        G = graph_from_edges(len(res["labels"]), res["labels"], res["edges"], len(res["cell"]["vertices"]) > 0)
        h = graph_hash(G)
        tol = HYPO_RTOL if res.get("stability") == "hypostatic" else PHI_RTOL
        for pid, phi, H in self.by_hash.get(h, []):
            if abs(phi - res["phi_J"]) <= tol * phi and same_graph(G, H):
                return pid
        return None


class _Done:
    """A finished future (serial runs compute at submission)."""

    def __init__(self, fn, *args):
        self._r = fn(*args)

    def result(self):
        return self._r

    def done(self):
        return True


BATCH = 8      # samples per task of a pool or a scheduler (`windowed`)


class SampleTraceback(Exception):
    """Where a sample raised inside a task, as text: the ``__cause__`` of the exception `windowed`
    re-raises when the task ran in another process (a pickled exception loses its frames)."""


def _batch(fn, args, seeds) -> list:
    """``fn(*args[:3], seed, *args[3:])`` for each seed, in order, as one task: [(True, result), ...],
    ending with (False, (exception, its traceback as text)) at the first seed that raises (the seeds
    after it are not run)."""
    import traceback

    out = []
    for seed in seeds:
        try:
            out.append((True, fn(*args[:3], seed, *args[3:])))
        except Exception as exc:  # noqa: BLE001 - re-raised by `windowed` at this sample, in order
            out.append((False, (exc, f"sample seed {seed}:\n" + "".join(traceback.format_exception(exc)))))
            break
    return out


class Runner:
    """Where tasks run: this process, a local process pool, or a dask.distributed scheduler.

    ``batch`` (default `BATCH` for a pool or a scheduler, 1 in this process): the samples `windowed`
    sends as one task.  A task costs the main process its dispatch (pickling, the pool's queue and
    result threads, the future): 0.5 ms a sample on the pbc N = 10 pass, ~16 % of a core at ~300
    samples a second, taken from the workers on a two-core machine (docs/discovery.md, Speed)."""

    def __init__(self, workers: int = 1, scheduler: str | None = None, batch: int | None = None):
        self.workers, self.scheduler = workers, scheduler
        self.batch = batch if batch is not None else (BATCH if scheduler or workers > 1 else 1)
        if self.batch < 1:
            raise ValueError(f"batch must be >= 1, got {self.batch}")
        self._ex = self._client = None

    def __enter__(self):
        if self.scheduler:
            try:
                from distributed import Client
            except ImportError:
                raise EnumjamError("--scheduler needs dask.distributed: pip install 'enumjam[dask]'") from None
            try:
                self._client = Client(self.scheduler, timeout=10)
            except Exception as exc:  # noqa: BLE001 - any connection failure is a user error here
                raise EnumjamError(f"cannot reach the dask scheduler at {self.scheduler}: {exc}") from None
            self.window = 8 * max(1, sum(self._client.nthreads().values()))
        elif self.workers > 1:
            self._ex = ProcessPoolExecutor(max_workers=self.workers, mp_context=multiprocessing.get_context("fork"))
            self.window = 8 * self.workers
        else:
            self.window = 1
        return self

    def submit(self, fn, *args):
        if self._client is not None:
            return self._client.submit(fn, *args, pure=False)
        if self._ex is not None:
            return self._ex.submit(fn, *args)
        return _Done(fn, *args)

    def __exit__(self, exc_type, *exc):
        if self._client is not None:
            self._client.close()
        if self._ex is not None:
            if exc_type is not None:
                self._stop_workers()
            self._ex.shutdown(wait=True, cancel_futures=True)
        return False

    def _stop_workers(self):
        """Kill the pool's workers of an interrupted or broken run (their unfinished tasks are redone
        on resume).  A worker killed while it waited for a task dies holding the task queue's lock, so
        the others could never read again; and the workers ignore SIGTERM (`enumjam.guard`: the main
        process saves first), so the pool's own terminate cannot stop them: waiting would never end."""
        procs = list((getattr(self._ex, "_processes", None) or {}).values())   # CPython's pid -> Process
        for p in procs:
            if p.is_alive():
                p.kill()
        for p in procs:
            p.join(timeout=10)


def windowed(runner: Runner, todo, args, fn=None):
    """Keep ``runner.window`` tasks in flight; yield (i, result) in sample order.

    ``todo`` holds (i, seed) pairs; each sample is ``fn(*args[:3], seed, *args[3:])`` (default
    `process_sample`; `enumjam.survey` runs its own per-cell record through it), ``runner.batch``
    consecutive samples to a task (`_batch`).  A sample that raises raises here, after every sample
    before it has been yielded, as with one task a sample."""
    fn = process_sample if fn is None else fn
    it = iter(todo)
    futs = collections.deque()

    def submit():
        chunk = [item for _, item in zip(range(runner.batch), it)]
        if chunk:
            futs.append(([i for i, _ in chunk], runner.submit(_batch, fn, args, [seed for _, seed in chunk])))
        return bool(chunk)

    while len(futs) < runner.window and submit():
        pass
    while futs:
        idx, f = futs.popleft()
        for i, (ok, res) in zip(idx, f.result()):
            if not ok:
                exc, where = res
                if exc.__traceback__ is None:          # raised in another process: say where
                    raise exc from SampleTraceback(where)
                raise exc
            yield i, res
        submit()


def _requested_discovery(out: Path, prior: list | None) -> int:
    """How many discovery samples the last discovery pass on ``out`` asked for (as its file says)."""
    if not prior:
        return 0
    try:
        return max(len(prior), int(C.load(out).get("discover_samples_requested", 0)))
    except (EnumjamError, OSError, ValueError, TypeError):
        return len(prior)


@guarded     # lock, validated arguments, no file replaced by accident (enumjam.guard)
def enumerate_packings(bc: str, n: int, samples: int, out, seed: int = 0, ratio: float = 1.4,
                       eps_pb: float = 1.0, eps_bb: float = 1.0, protocol: str = "paper",
                       p_target: float = 1e-7, workers: int = 1, scheduler: str | None = None,
                       dps: int = 50, progress: bool = True, write_every: float = 30.0,
                       discover_version: int | None = None, requested: int | None = None,
                       batch: int | None = None, keys: dict | None = None) -> dict:
    """Sample, classify and write the catalog ``out`` (resumable through ``<out>.log.jsonl``).

    ``protocol="discover"`` runs a discovery pass on top of the paper pass of ``out`` (if any): its
    ``samples`` discovery samples are logged in ``<out>.discover.log``, every id and count of the paper
    pass is kept, new classes get the next ids, and entries gain ``discover_count``.  Its sampler is
    ``discover_version`` (None: the current one, `enumjam.discover.VERSION`); a pass of a version that
    extends the version of the log it resumes first upgrades the log (`enumjam.logs.DiscoverLog.upgrade`).

    ``requested`` (a discovery pass; default ``samples``, never less) is the request the file records as
    ``discover_samples_requested`` while only ``samples`` are taken: a rebuild of a pass stopped mid-chunk
    rewrites its file as it was and samples nothing.

    ``batch``: samples per task on workers or a scheduler (`Runner`; the catalog does not depend on it).
    ``keys``: the exact keys (`quick_key` -> class id) of a discovery pass, carried from one call to the next
    on the same catalog (``catalog/generate.py`` extends a pass chunk by chunk): a key seen in an earlier
    chunk needs no float64 description in this one.  Filled in place; the catalog does not depend on it.
    """
    from .cell import validate
    from .protocols import PROTOCOLS

    validate(bc, n, ratio, eps_pb, eps_bb, p_target)
    if protocol not in PROTOCOLS:
        raise EnumjamError(f"unknown protocol {protocol!r}: choose one of {', '.join(PROTOCOLS)}")
    if samples < 1:
        raise EnumjamError(f"--samples must be >= 1, got {samples}")
    if workers < 1:
        raise EnumjamError(f"--workers must be >= 1, got {workers}")
    out = Path(out)
    meta = {"bc": bc, "n": n, "ratio": ratio, "eps_pp": 1.0, "eps_pb": eps_pb, "eps_bb": eps_bb,
            "protocol": protocol, "p_target": p_target, "seed": seed, "dps": dps,
            "seed_rule": f"sample i uses seed {seed} * {SEED_STRIDE} + i"}
    discovering = protocol == "discover"
    # the classes (and the paper pass's samples) live in <out>.log.jsonl; a discovery pass writes its
    # samples to the compact <out>.discover.log and appends new classes to the main log
    pmeta = {**meta, "protocol": "paper"} if discovering else meta
    log = C.ResumeLog(C.log_path(out), pmeta)
    from .discover import VERSION, sampler
    if discovering:
        sampler(bc, discover_version)           # an unknown version is refused before any work
    pass_version = VERSION[bc] if discover_version is None else discover_version
    archived = C.archived_discovery(out)          # earlier samplers' passes: their packings are kept
    if discovering:
        if requested is not None and requested > samples:
            # a request beyond what is taken only rewrites a pass as it was cut, never a run that samples
            have = len(C.discovery_classes(C.discover_log_path(out), meta)[0] or [])
            if have != samples:
                raise EnumjamError(f"requested={requested} > samples={samples} rebuilds a pass whose discovery "
                                   f"log holds exactly {samples} samples; {C.discover_log_path(out).name} "
                                   f"holds {have}")
        dlog = C.DiscoverLog(C.discover_log_path(out), {**meta, "discover_version": pass_version})
        prior, prior_version = dlog.classes, dlog.version
    else:
        # a discovery pass already run on ``out`` keeps its counts and its packings in the rewritten file
        dlog = None
        prior, prior_version = C.discovery_classes(C.discover_log_path(out), meta)
        prior_requested = _requested_discovery(out, prior)
    log.classes[:] = [with_margins(e, pmeta) for e in log.classes]
    reverify_classes(log, pmeta)
    pargs = (bc, n, ratio, eps_pb, eps_bb, "paper" if discovering else protocol, p_target)
    args = (bc, n, ratio, eps_pb, eps_bb, protocol, p_target, pass_version if discovering else None)
    # classes whose per-class work an interrupt cut short: redo them from their first sample's seed, with
    # the protocol (and the discovery sampler version) of the pass that sampled it
    known = {e["id"] for e in log.classes}
    first = {}
    for i in sorted(log.samples):
        c = log.samples[i]["class"]
        if c >= 0 and c not in known:
            first.setdefault(c, (log.samples[i]["seed"], pargs, None))
    for version, classes in C.discovery_passes(archived, prior, prior_version):
        for i, c in enumerate(classes):
            if c >= 0 and c not in known:
                first.setdefault(c, (sample_seed(seed, i), (*args[:5], "discover", p_target), version))
    for pid, (sd, a, version) in sorted(first.items()):
        res = process_sample(*a[:3], sd, *a[3:], version=version)
        log.add_class(new_entry(pid, res if "phi_J" in res else describe(res, p_target), p_target, dps))
    clf = Classifier(log.classes)
    if discovering:
        todo = [(i, sample_seed(seed, i)) for i in range(len(dlog.classes), samples)]
        n_paper = max(log.samples) + 1 if log.samples else 0
    else:
        todo = [(i, sample_seed(seed, i)) for i in range(samples) if i not in log.samples]
        n_paper = samples

    def document():
        if discovering:
            return C.build(pmeta, log.classes, log.samples, n_paper, discover=dlog.classes[:samples],
                           n_discover=requested or samples, archived=archived, discover_version=dlog.version)
        return C.build(meta, log.classes, log.samples, samples, discover=prior, n_discover=prior_requested,
                       archived=archived, discover_version=prior_version)

    bar = None
    if progress:
        from .progress import progress_bar
        bar = progress_bar(total=samples, initial=samples - len(todo), desc=f"{bc} N={n} {protocol}", unit="sample")
    keys = {} if keys is None else keys     # exact key (`quick_key`) -> class id, for a discovery pass
    pending = {}            # class id -> future of its catalog entry (the expensive per-class work)

    def harvest(block):
        for pid in sorted(pending):
            if block or pending[pid].done():
                log.add_class(pending.pop(pid).result())

    def classify(res, runner) -> int:
        """The class of one sample's result (a new class gets the next id and its entry as a task)."""
        if res["status"] == "failed":
            return -2
        if res["status"] == "rejected":
            return -1
        cls = keys.get(res["key"]) if "key" in res else None
        if cls is None and "key" in res:
            describe(res, p_target)
        cls = clf.match(res) if cls is None else cls
        if "key" in res:
            keys[res["key"]] = cls if cls is not None else clf.next_id
        if cls is None:
            cls = clf.add_result(res)
            pending[cls] = runner.submit(new_entry, cls, res, p_target, dps)
        return cls

    def upgrade(runner):
        """Retake the lost lines of a base-version discovery log with this version's fallback."""
        lost = dlog.lost()
        ubar = None
        if progress and lost:
            from .progress import progress_bar
            ubar = progress_bar(total=len(lost), desc=f"{bc} N={n} upgrade v{dlog.upgrade_from}->v{pass_version}",
                                unit="sample")
        retaken = {}
        try:
            for i, res in windowed(runner, [(i, sample_seed(seed, i)) for i in lost], args,
                                   fn=process_lost_sample):
                retaken[i] = classify(res, runner)
                harvest(block=False)
                if ubar is not None:
                    ubar.update(1)
        finally:
            if ubar is not None:
                ubar.close()
        harvest(block=True)
        log.sync()
        from .guard import _backup
        saved = dlog.upgrade(retaken, lambda p: _backup(p, move=False))
        kept = sum(1 for c in retaken.values() if c >= 0)
        print(f"enumjam: {dlog.path.name} upgraded to version {pass_version} of the {bc} sampler: {kept} of "
              f"{len(retaken)} lost samples retaken by its fallback (the old log is kept as {saved.name})",
              file=sys.stderr)

    last = time.monotonic()
    finished = False
    try:
        with Runner(workers, scheduler, batch) as runner:
            if discovering and dlog.upgrade_from is not None:
                upgrade(runner)
            for i, res in windowed(runner, todo, args):
                cls = classify(res, runner)
                if discovering:
                    dlog.add_sample(cls)
                else:
                    log.add_sample(i, res["seed"], cls)
                harvest(block=False)
                if bar is not None:
                    bar.update(1)
                    bar.set_postfix(classes=clf.next_id, refresh=False)
                if time.monotonic() - last > write_every:
                    log.sync()
                    if discovering:
                        dlog.sync()
                    C.atomic_write_json(out, document())
                    last = time.monotonic()
            harvest(block=True)
            reverify_classes(log, pmeta)
            finished = True
    finally:
        if bar is not None:
            bar.close()
        if not finished:
            try:
                harvest(block=False)
            except Exception:  # noqa: BLE001 - an interrupted worker: its class is redone on resume
                pass
        # save everything, even when a log found its file replaced (`logs._AppendOnly`): that error is
        # raised once the rest is saved, and never over an interrupt or error already on its way out
        problems = []

        def attempt(fn):
            try:
                fn()
            except EnumjamError as exc:
                problems.append(exc)

        attempt(log.sync)
        if discovering:
            attempt(dlog.close)
        cat = document()
        C.atomic_write_json(out, cat)
        attempt(log.close)
        if problems and finished:
            raise problems[0]
        for exc in problems:
            print(f"enumjam: {exc}", file=sys.stderr)
    return cat
