"""What a user sees while long work runs: progress bars and the first-run compile notice.

* `progress_bar`: tqdm when stderr is a terminal; otherwise (a log file, a pipe, CI) a plain line
  every ``step`` per cent and one at the end, instead of tqdm's carriage-return redraws.
* `kernels_cold`: whether Numba will have to compile enumjam's kernels (some jitted module without
  an up-to-date on-disk cache index ``__pycache__/<module>.<function>-<line>.pyXY.nbi``), decided
  from the sources' hashes and the index files without importing Numba.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

_PKG = Path(__file__).resolve().parent
# the modules that hold @njit(cache=True) kernels
JIT_MODULES = ("fire.py", "protocols.py", "potentials/__init__.py", "potentials/pairs.py",
               "potentials/springs.py", "potentials/walls.py")


class PlainProgress:
    """tqdm's interface (update, set_postfix, close) writing one plain line every ``step`` per cent."""

    def __init__(self, total, initial=0, desc="", unit="it", step=5.0, file=None):
        self.total, self.n, self.desc, self.unit = total, initial, desc, unit
        self.step = step
        self.file = file if file is not None else sys.stderr
        self.postfix = ""
        self.t0 = time.monotonic()
        self.n0 = initial
        self._next = self._bucket(initial) + 1
        self._printed = None
        self._closed = False

    def _bucket(self, n):
        return int(100.0 * n / self.total // self.step) if self.total else 0

    def _line(self):
        el = time.monotonic() - self.t0
        done = self.n - self.n0
        pct = 100.0 * self.n / self.total if self.total else 100.0
        eta = el / done * (self.total - self.n) if done else float("nan")
        eta_s = f", ETA {eta:.0f} s" if done and self.n < self.total else ""
        post = f", {self.postfix}" if self.postfix else ""
        return f"{self.desc}: {self.n}/{self.total} {self.unit}s ({pct:.0f}%), {el:.1f} s{eta_s}{post}"

    def update(self, k=1):
        self.n += k
        if self.total and self._bucket(self.n) >= self._next:
            self._next = self._bucket(self.n) + 1
            self._show()

    def _show(self):
        self._printed = self.n
        print(self._line(), file=self.file, flush=True)

    def set_postfix(self, **kw):
        self.postfix = ", ".join(f"{k}={v}" for k, v in kw.items())

    def close(self):
        if not self._closed:
            self._closed = True
            if self._printed != self.n:       # the final state not yet shown
                self._show()


def progress_bar(total, initial=0, desc="", unit="it"):
    """tqdm on a terminal, `PlainProgress` otherwise (stderr redirected)."""
    if sys.stderr.isatty():
        from tqdm import tqdm
        return tqdm(total=total, initial=initial, desc=desc, unit=unit, dynamic_ncols=True)
    return PlainProgress(total, initial=initial, desc=desc, unit=unit)


def _cache_dirs(src: Path) -> list:
    """Where Numba keeps the cache of ``src``: NUMBA_CACHE_DIR/<folder>_<sha1 of the folder path> when that
    variable is set (numba.core.caching.UserProvidedCacheLocator), else __pycache__ beside the source."""
    import hashlib

    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        folder = os.path.dirname(os.path.abspath(src))
        return [Path(root) / f"{os.path.basename(folder)}_{hashlib.sha1(folder.encode()).hexdigest()}"]
    return [src.parent / "__pycache__"]


def _index_fresh(index: Path, digest: bytes, version: str | None) -> bool:
    """A Numba cache index is fresh when it was written by this Numba version for this source: the
    file is pickle(version) + pickle((source stamp, overloads)), the stamp being the SHA-256 of the
    source (Numba >= 0.60), so the digest must occur in it verbatim (nothing is unpickled but the
    version string)."""
    import pickle

    try:
        with open(index, "rb") as fh:
            v = pickle.load(fh)
            rest = fh.read()
    except Exception:  # noqa: BLE001 - unreadable index: Numba recompiles too
        return False
    return (version is None or v == version) and digest in rest


def kernels_cold(pkg: Path = _PKG, modules=JIT_MODULES) -> bool:
    """True when Numba will compile: some jitted module has no cache index, or a stale one."""
    import hashlib
    from importlib import metadata

    try:
        version = metadata.version("numba")
    except metadata.PackageNotFoundError:
        version = None
    for rel in modules:
        src = pkg / rel
        if not src.is_file():
            continue
        digest = hashlib.sha256(src.read_bytes()).digest()
        found = [f for d in _cache_dirs(src) if d.is_dir() for f in d.glob(f"{src.stem}.*.nbi")]
        if not found or not all(_index_fresh(f, digest, version) for f in found):
            return True
    return False


def compile_notice(file=None) -> bool:
    """Print one line when the kernels will be compiled; return whether it was printed."""
    if kernels_cold():
        print("enumjam: compiling kernels (first run only)", file=file or sys.stderr, flush=True)
        return True
    return False
