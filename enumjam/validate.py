"""Input checks made before any work starts: argument types, output paths, plot formats, problem sizes,
and strict JSON (no NaN or Infinity) on the way out.

Size limits (refused without ``--force``; the estimates are printed with the refusal):
- `jam` / `enumerate`: N <= MAX_DISKS = 256 disks.  Every FIRE step visits all N (N - 1) / 2 pairs
  (pair lists sized to that), so memory ~ 56 N^2 / 2 bytes and time grows at least as N^2 per step times
  a number of steps that grows with N; the catalogs and the paper stop at N = 8.
- `tessellate`: n_rows * n_cols <= MAX_CELLS = 400 cells (20 x 20; the paper's assemblies are 6 x 6).
  The linear response solves one sparse system per angle and pressure with ~2 (N + 1) DOFs per cell.
"""
from __future__ import annotations

import argparse
import math
import os
import tempfile
from pathlib import Path

from .errors import EnumjamError

MAX_DISKS = 256
MAX_CELLS = 400
MIN_DPS = 20


# ------------------------------------------------------------------ argparse types
def _number(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"not a finite number: {text!r}")
    return v


def positive_float(text: str) -> float:
    """A finite number > 0."""
    v = _number(text)
    if not v > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def _integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def int_between(lo: int, hi: int | None = None):
    """An argparse type: an integer in lo..hi, or >= lo without ``hi`` (an upper bound where a larger
    value only runs forever)."""
    def parse(text: str) -> int:
        v = _integer(text)
        if v < lo or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"must be >= {lo}, got {v}" if hi is None
                                             else f"must be an integer in {lo}..{hi:,}, got {v}")
        return v
    parse.__name__ = f"integer >= {lo}" if hi is None else f"integer in {lo}..{hi}"
    return parse


def int_at_least(lo: int):
    """An argparse type: an integer >= lo."""
    return int_between(lo)


def float_in(lo: float, hi: float):
    """An argparse type: a finite number with lo < v <= hi."""
    def parse(text: str) -> float:
        v = _number(text)
        if not lo < v <= hi:
            raise argparse.ArgumentTypeError(f"must lie in ({lo:g}, {hi:g}], got {text!r}")
        return v
    parse.__name__ = f"number in ({lo}, {hi}]"
    return parse


MAX_DPS = 1000              # mpmath digits: 40 are what the catalog keeps
MAX_SAMPLES = 10**9         # samples of one run (the longest committed pass: 1.7 x 10^6)
MAX_SHEAR_STEPS = 10_000    # quasistatic shear steps (the paper's 10)

nonneg_int = int_at_least(0)
positive_int = int_at_least(1)
dps_int = int_between(MIN_DPS, MAX_DPS)
samples_int = int_between(1, MAX_SAMPLES)
shear_steps_int = int_between(2, MAX_SHEAR_STEPS)


MAX_RANGE_POINTS = 10_000


def nonempty_text(text: str) -> str:
    """An argparse type for a name that must be given when the option is (a file, a folder, an
    address): an empty or blank value is refused instead of being taken as the option left out."""
    if not text.strip():
        raise argparse.ArgumentTypeError("is empty: give a value or leave the option out")
    return text


def range_values(text: str, example: str = "1e-7:1e-2:11") -> tuple[float, float, int]:
    """LO:HI:K -> (LO, HI, K), and a single number X -> (X, X, 1): finite numbers 0 < LO <= HI and an
    integer 1 <= K <= MAX_RANGE_POINTS, else an EnumjamError saying which (``example``: the form shown
    when the text is not numbers).  The one reader of the
    log-spaced ranges (`log_range` at parsing; `mechanics.compression.parse_pressures` and the modes
    command's --delta-range add their own bounds)."""
    parts = text.split(":")
    try:
        vals = [float(v) for v in parts]
    except ValueError:
        raise EnumjamError(f"must look like {example}, got {text!r}") from None
    if len(vals) not in (1, 3) or not all(math.isfinite(v) for v in vals):
        raise EnumjamError(f"must be LO:HI:K (or one number) with finite numbers, got {text!r}")
    if len(vals) == 1:
        vals = [vals[0], vals[0], 1.0]
    if not 0 < vals[0] <= vals[1]:
        raise EnumjamError(f"needs 0 < LO <= HI, got {text!r}")
    if vals[2] != int(vals[2]) or not 1 <= vals[2] <= MAX_RANGE_POINTS:
        raise EnumjamError(f"the count K must be an integer in 1..{MAX_RANGE_POINTS}, got {text!r}")
    return vals[0], vals[1], int(vals[2])


def log_range(text: str) -> str:
    """An argparse type for LO:HI:K (or a single number), as `range_values` reads it.  Returns the
    text; the command parses it further."""
    try:
        range_values(text)
    except EnumjamError as e:
        raise argparse.ArgumentTypeError(str(e)) from None
    return text


# ------------------------------------------------------------------ outputs
def check_output(path, what: str = "output") -> None:
    """``path`` can be written: not a directory, and its folder exists (or can be made) and takes a file.
    Probed by creating and removing a temporary file, so it also holds for root and read-only mounts."""
    if not str(path).strip():
        raise EnumjamError(f"{what} is empty: give a file name")
    p = Path(path)
    if p.is_dir():
        raise EnumjamError(f"{what} {p} is a directory, not a file")
    parent = p.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise EnumjamError(f"{what} {p}: {parent} is not a directory")
    try:
        fd, probe = tempfile.mkstemp(prefix=".enumjam-probe-", dir=parent)
    except OSError as exc:
        raise EnumjamError(f"{what} {p} cannot be written ({exc.strerror} in {parent})") from None
    os.close(fd)
    os.unlink(probe)
    if p.exists() and not os.access(p, os.W_OK):
        raise EnumjamError(f"{what} {p} is not writable")


def plot_formats() -> dict:
    """Extensions matplotlib can save, with their descriptions."""
    from matplotlib.backend_bases import FigureCanvasBase
    return FigureCanvasBase.get_supported_filetypes()


def check_plot(path, extra=()) -> None:
    """A plot path: a format matplotlib knows (from the extension) and a writable place, checked before
    the computation so that a bad --plot never costs the results."""
    p = Path(path)
    ext = p.suffix.lower().lstrip(".")
    fmts = plot_formats()
    if ext not in fmts:
        raise EnumjamError(f"--plot {p}: unknown image format {ext or '(no extension)'!r}; "
                           f"use one of {', '.join(sorted(fmts))}")
    for q in (p, *extra):
        check_output(q, "--plot")


# ------------------------------------------------------------------ sizes
def _human(nbytes: float) -> str:
    for unit in ("B", "KB", "MB", "GB", "TB", "PB"):
        if nbytes < 1024 or unit == "PB":
            return f"{nbytes:.0f} {unit}"
        nbytes /= 1024


def check_disks(n: int, force: bool = False) -> None:
    """Refuse N > MAX_DISKS without --force, with the memory of the pair lists and the time per 1000
    FIRE steps at ~10 ns per pair visit (benchmarks/bench_jam: 0.26 us a step for the 28 pairs of N = 8)."""
    if n > MAX_DISKS and not force:
        pairs = n * (n - 1) // 2
        raise EnumjamError(f"N = {n} is beyond the documented limit N <= {MAX_DISKS}: each FIRE step visits "
                           f"{pairs:.3g} pairs (pair lists ~{_human(56.0 * pairs)}, ~{1e-5 * pairs:.3g} s per "
                           f"1000 FIRE steps, and jamming takes 10^4 steps or more); use --force to try anyway")


def check_cells(n_rows: int, n_cols: int, disks_per_cell: int, force: bool = False) -> None:
    """Refuse an assembly of more than MAX_CELLS cells without --force, with its size."""
    cells = n_rows * n_cols
    if cells > MAX_CELLS and not force:
        dof = 2 * cells * disks_per_cell + 2 * (n_rows + 1) * (n_cols + 1)
        raise EnumjamError(f"--size {n_rows} x {n_cols} = {cells} cells is beyond the documented limit of "
                           f"{MAX_CELLS} cells: ~{dof} degrees of freedom, one sparse solve per angle and "
                           f"pressure after a FIRE relaxation of the whole assembly (minutes to hours); "
                           f"use --force to run it anyway")


def max_workers() -> int:
    """The most local worker processes a run may start: 8 per core (more is a cluster's job, --scheduler)."""
    return 8 * (os.cpu_count() or 1)


def check_workers(workers: int) -> None:
    """Refuse more local workers than `max_workers` (each is a Python process of ~100 MB)."""
    if workers > max_workers():
        raise EnumjamError(f"--workers {workers} is more than {max_workers()} (8 per core of this machine); "
                           "for more, run a dask cluster and pass --scheduler")


def check_enumerate_args(a: dict, force: bool = False) -> None:
    """Every argument of `enumerate_packings` (a dict of its bound arguments), before any work."""
    from .cell import validate
    from .protocols import PROTOCOLS

    validate(a["bc"], a["n"], a["ratio"], a["eps_pb"], a["eps_bb"], a["p_target"])
    if a["protocol"] not in PROTOCOLS:
        raise EnumjamError(f"unknown protocol {a['protocol']!r}: choose one of {', '.join(PROTOCOLS)}")
    for name, lo in (("samples", 1), ("workers", 1), ("seed", 0), ("dps", MIN_DPS)):
        v = a[name]
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise EnumjamError(f"--{name} must be an integer >= {lo}, got {v!r}")
    check_workers(a["workers"])
    req = a.get("requested")
    if req is not None and a["protocol"] != "discover":
        raise EnumjamError("requested is for rebuilding a discovery pass (protocol 'discover') only")
    if req is not None and (isinstance(req, bool) or not isinstance(req, int) or req < a["samples"]):
        raise EnumjamError(f"requested must be an integer >= samples ({a['samples']}), got {req!r}")
    check_disks(a["n"], force)


# ------------------------------------------------------------------ strict JSON
def finite_or_null(obj, path: str = ""):
    """(copy of obj with every NaN / Infinity replaced by None, {path: 'nan' | 'inf' | '-inf'})."""
    import numpy as np

    bad = {}

    def walk(o, at):
        if isinstance(o, dict):
            return {k: walk(v, f"{at}.{k}" if at else str(k)) for k, v in o.items()}
        if isinstance(o, (list, tuple)):
            return [walk(v, f"{at}[{i}]") for i, v in enumerate(o)]
        if isinstance(o, np.ndarray):
            return walk(o.tolist(), at)
        if isinstance(o, (bool, np.bool_)):
            return bool(o)
        if isinstance(o, (np.integer,)):
            return int(o)
        if isinstance(o, (float, np.floating)):
            if math.isfinite(o):
                return float(o)
            bad[at] = repr(float(o))
            return None
        return o

    return walk(obj, path), bad
