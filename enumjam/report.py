"""Report writing shared by the scripts in studies/ and benchmarks/: markdown tables, number
formatting, the machine line, and rewriting one marked section of a markdown file.

A section is the block between ``<!-- name -->`` and ``<!-- /name -->``; `write_section` replaces it
in place (or appends it), so each script owns its own block of a shared results file and nothing
else in that file is touched.
"""
from __future__ import annotations

import datetime
import os
import platform
import re
from pathlib import Path

import numpy as np

RESULTS_HEADER = ("# Results\n\nWritten by the scripts beside this file; the machine is shared and noisy, "
                  "so compare ratios measured in the same run.\n")


def machine() -> str:
    """'x86_64, 2 cores, Python 3.11.7, 2026-12-15': where and when a table was measured."""
    return (f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"{datetime.date.today().isoformat()}")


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
