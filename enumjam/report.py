"""Report writing shared by the scripts in studies/ and benchmarks/: markdown tables, number
formatting, the machine line, what other processes took of the cores while a benchmark ran, and
rewriting one marked section of a markdown file.

A section is the block between ``<!-- name -->`` and ``<!-- /name -->``; `write_section` replaces it
in place (or appends it), so each script owns its own block of a shared results file and nothing
else in that file is touched.
"""
from __future__ import annotations

import datetime
import os
import platform
import re
import time
from pathlib import Path

import numpy as np

RESULTS_HEADER = ("# Results\n\nWritten by the scripts beside this file; the machine is shared and noisy, "
                  "so compare ratios measured in the same run.\n")


def machine() -> str:
    """'x86_64, 2 cores, Python 3.11.7, 2026-12-15': where and when a table was measured."""
    return (f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"{datetime.date.today().isoformat()}")


def _busy_seconds():
    """(busy, steal) CPU seconds of the whole machine since boot, summed over its cores, from the
    first line of /proc/stat (busy = user + nice + system + irq + softirq, guest time being inside user;
    idle, iowait and steal left out; steal, apart, is time the hypervisor gave this virtual machine's
    cores to other guests).  None where /proc/stat is missing (not Linux).  In a container /proc/stat
    may describe the whole host."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
    except OSError:
        return None
    if not fields or fields[0] != "cpu":
        return None
    v = [int(x) for x in fields[1:9]] + [0] * max(0, 9 - len(fields))
    user, nice, system, _idle, _iowait, irq, softirq, steal = v[:8]
    hz = os.sysconf("SC_CLK_TCK")
    return (user + nice + system + irq + softirq) / hz, steal / hz


class CpuShare:
    """What other processes took of the machine's cores while a block of code ran.

        with CpuShare() as share:
            ...                      # the benchmark
        share.others / share.wall    # mean number of cores the rest of the machine kept busy

    others = (busy CPU seconds of the machine, `_busy_seconds`) - (this process's own user + system
    seconds, `os.times`), over the block; steal likewise (time the host gave to other guests, which
    no process here sees).  A 1-minute load average read at the start says what ran before the
    benchmark, not beside it; this measures the block itself.  Child processes of this one count as
    others.  ``others`` is None where /proc/stat is missing."""

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
        return False

    def start(self):
        """Start measuring (what entering the block does); returns self."""
        self._t0 = time.perf_counter()
        self._b0 = _busy_seconds()
        t = os.times()
        self._own0 = t.user + t.system
        return self

    def stop(self):
        """Stop measuring (what leaving the block does): sets wall, own, others and steal (seconds)."""
        self.wall = time.perf_counter() - self._t0
        t = os.times()
        self.own = t.user + t.system - self._own0
        b1 = _busy_seconds()
        if self._b0 is None or b1 is None:
            self.others = self.steal = None
        else:
            self.others = max(0.0, b1[0] - self._b0[0] - self.own)
            self.steal = b1[1] - self._b0[1]
        return self

    def line(self) -> str:
        """'other processes kept 0.03 cores busy on average (steal 0.00) over the 412 s run'."""
        if self.others is None:
            return f"other processes not measured (no /proc/stat) over the {self.wall:.0f} s run"
        return (f"other processes kept {self.others / self.wall:.2f} cores busy on average (host steal "
                f"{self.steal / self.wall:.2f}) over the {self.wall:.0f} s run")


def table(header: list, rows: list) -> str:
    """A markdown table; cells are written with str()."""
    out = ["| " + " | ".join(str(h) for h in header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def num(x, fmt: str = ".3g") -> str:
    """A number for a table: '-' for None, 'nan' for a non-finite float, else format(x, fmt)."""
    if x is None:
        return "-"
    if isinstance(x, (float, np.floating)) and not np.isfinite(x):
        return "nan"
    return format(x, fmt)


def write_section(path: Path | str, name: str, markdown: str, header: str = RESULTS_HEADER) -> None:
    """Replace (or append) the block between <!-- name --> and <!-- /name --> of the markdown file
    ``path``; a missing file is created with ``header``.  The rest of the file is kept as it is."""
    path = Path(path)
    text = path.read_text() if path.exists() else header
    block = f"<!-- {name} -->\n{markdown.strip()}\n<!-- /{name} -->"
    pat = re.compile(rf"<!-- {re.escape(name)} -->.*?<!-- /{re.escape(name)} -->", re.S)
    text = pat.sub(lambda _: block, text) if pat.search(text) else text.rstrip() + "\n\n" + block + "\n"
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
