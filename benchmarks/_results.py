"""Shared by the benchmark scripts: each rewrites its own section of benchmarks/RESULTS.md
(the helpers themselves live in `enumjam.report`)."""
from __future__ import annotations

from pathlib import Path

from enumjam.report import CpuShare, machine, table
from enumjam.report import write_section as _write_section

RESULTS = Path(__file__).with_name("RESULTS.md")
HEADER = ("# Benchmark results\n\nWritten by the scripts in this folder; the machine is shared and noisy, "
          "so compare ratios measured in the same run.\n")

__all__ = ["RESULTS", "CpuShare", "machine", "table", "write_section"]


def write_section(name: str, markdown: str) -> None:
    """Replace (or append) the block between <!-- name --> and <!-- /name --> in benchmarks/RESULTS.md."""
    _write_section(RESULTS, name, markdown, header=HEADER)
