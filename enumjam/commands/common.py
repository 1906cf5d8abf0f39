"""Argument types and helpers shared by the subcommands (the checks themselves: `enumjam.validate`)."""
from __future__ import annotations

import json
import sys

from ..validate import (  # noqa: F401  (the argument types the subcommands import from here)
    check_output,
    check_plot,
    dps_int,
    float_in,
    int_at_least,
    log_range,
    nonempty_text,
    nonneg_int,
    positive_float,
    positive_int,
    samples_int,
    shear_steps_int,
)


def add_sampling_arguments(p, what: str, n_type=int) -> None:
    """The options every seeded sampler shares (`enumerate`, `survey`): --bc, --n, --samples (of
    ``what``), --seed, --workers, --scheduler."""
    from ..cell import BOUNDARIES

    p.add_argument("--bc", required=True, choices=BOUNDARIES, help="boundary")
    p.add_argument("--n", type=n_type, required=True, help="number of disks (N <= 256 without --force)")
    p.add_argument("--samples", type=samples_int, required=True,
                   help=f"number of {what} S (an existing file is extended, never shrunk)")
    p.add_argument("--seed", type=nonneg_int, default=0, help="base seed K: sample i uses seed K*1000000 + i")
    p.add_argument("--workers", type=positive_int, default=1, help="local worker processes")
    p.add_argument("--scheduler", type=nonempty_text, default=None, metavar="ADDRESS",
                   help="address of a running dask.distributed scheduler")


def emit_json(obj) -> None:
    """Print strict JSON: a NaN or Infinity becomes null and is listed, with its value, under
    ``null_fields`` (a JSON reader rejects bare NaN)."""
    from ..validate import finite_or_null

    obj, bad = finite_or_null(obj)
    if bad and isinstance(obj, dict):
        obj["null_fields"] = {k: f"not a finite number ({v})" for k, v in bad.items()}
    json.dump(obj, sys.stdout, indent=1, allow_nan=False)
    sys.stdout.write("\n")
