"""What a user sees while long work runs: progress bars and the first-run compile notice.

* `progress_bar`: tqdm when stderr is a terminal; otherwise (a log file, a pipe, CI) a plain line
  every ``step`` per cent and one at the end, instead of tqdm's carriage-return redraws.
* `compile_notice`: one line on stderr when Numba actually compiles a kernel (a cache miss), printed
  at the first compilation, i.e. after the command has validated its input, and never when every
  kernel loads from the on-disk cache.
"""
from __future__ import annotations

import sys
import time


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

    def set_postfix(self, refresh=True, **kw):
        """tqdm's signature: ``refresh`` only concerns tqdm's redraw, it is not a field."""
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


NOTICE = "enumjam: compiling kernels (first run only)"


_LISTENER = None


def compile_notice(file=None):
    """Print `NOTICE` once, when Numba starts its first compilation in this process.

    Listens to Numba's ``numba:compile`` event, which the dispatcher triggers only on a cache miss
    (a kernel loaded from the ``cache=True`` disk cache fires nothing).  Installed once per process
    (later calls return the same listener, printing to ``file``); `remove_compile_notice` removes it."""
    global _LISTENER
    from numba.core import event

    class _Notice(event.Listener):
        printed = False

        def on_start(self, ev):
            if not self.printed:
                self.printed = True
                print(NOTICE, file=self.file or sys.stderr, flush=True)

        def on_end(self, ev):
            pass

    if _LISTENER is None:
        _LISTENER = _Notice()
        event.register("numba:compile", _LISTENER)
    _LISTENER.file = file
    return _LISTENER


def remove_compile_notice() -> None:
    """Unregister the listener of `compile_notice` (if installed)."""
    global _LISTENER
    if _LISTENER is not None:
        from numba.core import event
        event.unregister("numba:compile", _LISTENER)
        _LISTENER = None
