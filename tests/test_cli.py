"""The CLI: JSON output of `jam`, and bad input as one line and a non-zero exit, never a traceback."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    return subprocess.run([sys.executable, "-m", "enumjam", *args], capture_output=True, text=True, timeout=300,
                          check=False, cwd=ROOT)


def test_jam_json_fields():
    r = run("jam", "--bc", "flw", "--n", "4", "--seed", "3", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for key in ("bc", "n", "ratio", "seed", "phi", "pressure", "stress", "n_contacts", "n_rattlers", "n_dof",
                "stability", "max_force", "radii", "positions", "vertices", "contacts", "seconds"):
        assert key in d
    assert len(d["stress"]) == 3 and d["stability"] in ("isostatic", "hypostatic", "hyperstatic")
    assert d["pressure"] == pytest.approx(0.5 * (d["stress"][0] + d["stress"][1]), rel=1e-6)
    assert all(isinstance(b, int) or str(b).startswith("w") for e in d["contacts"] for b in e)
    assert d["max_force"] < 1e-12


def test_jam_plot(tmp_path):
    out = tmp_path / "cell.png"
    r = run("jam", "--bc", "pbc", "--n", "4", "--plot", str(out))
    assert r.returncode == 0 and out.stat().st_size > 1000
    deep = tmp_path / "new" / "folder" / "cell.svg"          # folders that do not exist yet are made
    r = run("jam", "--bc", "pbc", "--n", "4", "--plot", str(deep))
    assert r.returncode == 0 and deep.read_text().lstrip().startswith("<?xml"), r.stderr


@pytest.mark.parametrize("args", [
    ["jam", "--bc", "box", "--n", "4"],
    ["jam", "--bc", "pbc", "--n", "1"],
    ["jam", "--bc", "pbc", "--n", "5"],
    ["jam", "--bc", "pbc", "--n", "4", "--ratio", "0"],
    ["jam", "--bc", "pbc", "--n", "4", "--ratio", "-1.4"],
    ["jam", "--bc", "pbc", "--n", "4", "--p-target", "-1e-7"],
    ["jam", "--bc", "pbc", "--n", "4", "--p-target", "2"],
    ["jam", "--bc", "fxw", "--n", "4", "--eps-pb", "-1"],
    ["jam", "--bc", "flw", "--n", "4", "--eps-bb", "-0.1"],
    ["jam", "--bc", "pbc", "--n", "four"],
    ["jam", "--bc", "pbc", "--n", "4", "--protocol", "slow"],
    ["jam", "--bc", "pbc", "--n", "4", "--seed", "-1"],
    ["jam", "--bc", "pbc", "--n", "4", "--p-tol", "0"],
    ["jam", "--bc", "pbc", "--n", "4", "--ftol", "-1"],
    ["jam", "--bc", "pbc", "--n", "4", "--ratio", "nan"],
    ["jam", "--bc", "pbc", "--n", "4", "--p-target", "inf"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "5", "--dps", "0"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "0"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "5", "--workers", "0"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "5", "--seed", "-3"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "5", "--protocol", "discover", "--discover-version", "99"],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "5", "--discover-version", "3"],
    ["jam", "--bc", "pbc", "--n", "4", "--protocol", "discover", "--discover-version", "99"],
    ["modes", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--dps", "5"],
    ["modulus", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--theta-steps", "0"],
    ["modulus", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--shear-steps", "1"],
    ["modulus", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--dgamma", "-1e-9"],
    ["tessellate", "--catalog", "catalog/flw/N4.json", "--id", "0"],
    ["tessellate", "--catalog", "catalog/flw/N4.json", "--id", "0", "--size", "0"],
    ["catalog", "no/such/folder"],
    ["modulus", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--pressures", "1e-7:1e-2:inf"],
    ["modulus", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--pressures", "nan:1e-2:5"],
    ["modes", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--delta-range", "1e-10:inf:5"],
    ["tessellate", "--catalog", "catalog/flw/N4.json", "--id", "0", "--size", "2", "--pressures", "1e-2:1e-7:3"],
    ["analyze", "--catalog", "catalog/fxw/N4.json", "--pressures", "1e-7:1e-2:2.5"],
    ["modes", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--delta-range", "1e-3:5:5"],
    ["jam", "--bc", "pbc", "--n", "4", "--plot", ""],
    ["modulus", "--catalog", "catalog/fxw/N4.json", "--id", "0", "--plot", " "],
    ["enumerate", "--bc", "fxw", "--n", "4", "--samples", "5", "--scheduler", ""],
    ["gallery", "--mechanics", ""],
    ["gallery", "--out", ""],
    ["modes", "--cell", ""],
    ["tessellate", "--catalog", "", "--id", "0", "--size", "2"],
    ["gallery", "--mechanics", "no/such/folder", "--out", "no/such/site"],
])
def test_bad_input_is_one_line(args):
    r = run(*args)
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.strip().splitlines() if ln]
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and "error" in lines[0]


@pytest.mark.parametrize("text", ["1e-7:1e-2:inf", "nan:1e-2:5", "1e-2:1e-7:3", "1e-7:1e-2:2.5", "1e-7:abc",
                                  "1e-7:1e-2", "0:1e-2:5", "1e-7:1e-2:0", "1e-7:1e-2:100000", ""])
def test_range_parsers_refuse_what_the_argument_type_refuses(text):
    """--pressures and --delta-range are read by one parser (`validate.range_values`): the library
    functions behind them (which Python callers use without argparse) refuse every text the argument
    type refuses, with an EnumjamError naming the option (inf and nan counts were OverflowError and
    ValueError tracebacks in `parse_pressures`)."""
    import argparse

    from enumjam.commands.modes import parse_range
    from enumjam.errors import EnumjamError
    from enumjam.mechanics.compression import parse_pressures
    from enumjam.validate import log_range

    with pytest.raises(argparse.ArgumentTypeError):
        log_range(text)
    for parse, option in ((parse_pressures, "--pressures"), (parse_range, "--delta-range")):
        with pytest.raises(EnumjamError, match=option):
            parse(text)


def test_range_parsers_read_the_same_grid():
    """An accepted LO:HI:K gives K log-spaced values from LO to HI in both parsers, equal ratios."""
    from enumjam.commands.modes import parse_range
    from enumjam.mechanics.compression import parse_pressures

    for text in ("1e-7:1e-2:11", "2e-6:3e-3:4"):
        lo, hi, k = (float(v) for v in text.split(":"))
        for g in (parse_pressures(text), parse_range(text)):
            assert len(g) == k and g[0] == pytest.approx(lo, rel=1e-15) and g[-1] == pytest.approx(hi, rel=1e-15)
            r = g[1:] / g[:-1]
            assert np.allclose(r, r[0], rtol=1e-12)
    assert list(parse_pressures("3e-5")) == [3e-5]


def test_version():
    import enumjam

    r = run("--version")
    assert r.returncode == 0 and r.stdout == f"enumjam {enumjam.__version__}\n"


def test_negative_number_is_read_as_a_value():
    """`--p-target -1e-7` (no '=') reaches the range check instead of "expected one argument"."""
    for args in (["--p-target", "-1e-7"], ["--p-target=-1e-7"], ["--ratio", "-1.4"], ["--seed", "-2"]):
        r = run("jam", "--bc", "pbc", "--n", "4", *args)
        assert r.returncode == 2 and "expected one argument" not in r.stderr
        assert (">= 0" in r.stderr or "> 0" in r.stderr), r.stderr


def test_help_shows_every_default_and_choice():
    import argparse
    import re

    from enumjam.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        text = " ".join(p.format_help().split())
        for a in p._actions:
            if not a.option_strings or a.help == argparse.SUPPRESS:
                continue
            if a.choices:
                assert "{" + ",".join(map(str, a.choices)) + "}" in text, (name, a.dest)
            if a.default not in (None, False, "", argparse.SUPPRESS) and not a.required:
                assert f"(default: {a.default})" in text, (name, a.dest)
    usage = " ".join(sub.choices["tessellate"].format_usage().split())
    assert re.search(r"\(--layout ROWS \| --size n\)", usage)      # one of the two is required
    assert "{pbc,fxw,flw}" in sub.choices["enumerate"].format_usage()


@pytest.mark.parametrize("args,says", [
    (["modes", "--catalog", "fxw/N4", "--id", "999"], "no packing with id 999"),
    (["analyze", "--catalog", "fxw/N4", "--out", "catalog/fxw/N4.json"], "is not a mechanics companion"),
    (["tessellate", "--catalog", "flw/N4", "--id", "999", "--size", "2"], "no packing with id 999"),
])
def test_every_catalog_option_takes_a_committed_name(args, says):
    """--catalog fxw/N4 names the committed catalog in every command (as in `enumjam catalog` and the
    gallery): the run reaches the checks that need the catalog read, past the file lookup."""
    r = run(*args)
    assert r.returncode == 2 and says in r.stderr and "not found" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
