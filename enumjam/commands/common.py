"""Argument types and helpers shared by the subcommands (the checks themselves: `enumjam.validate`)."""
from __future__ import annotations

import json
import sys

from ..validate import (  # noqa: F401  (the argument types the subcommands import from here)
    check_output,
    check_plot,
    dps_int,
    int_at_least,
    log_range,
    nonneg_int,
    positive_float,
    positive_int,
)


def emit_json(obj) -> None:
    """Print strict JSON: a NaN or Infinity becomes null and is listed, with its value, under
    ``null_fields`` (a JSON reader rejects bare NaN)."""
    from ..validate import finite_or_null

    obj, bad = finite_or_null(obj)
    if bad and isinstance(obj, dict):
        obj["null_fields"] = {k: f"not a finite number ({v})" for k, v in bad.items()}
    json.dump(obj, sys.stdout, indent=1, allow_nan=False)
    sys.stdout.write("\n")
