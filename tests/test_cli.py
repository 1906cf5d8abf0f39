"""The CLI: JSON output of `jam`, and bad input as one line and a non-zero exit, never a traceback."""
import json
import subprocess
import sys

import pytest


def run(*args):
    return subprocess.run([sys.executable, "-m", "enumjam", *args], capture_output=True, text=True, timeout=300)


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
])
def test_bad_input_is_one_line(args):
    r = run(*args)
    assert r.returncode != 0
    lines = [ln for ln in r.stderr.strip().splitlines() if ln]
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr and "error" in lines[0]


def test_version():
    import enumjam

    r = run("--version")
    assert r.returncode == 0 and r.stdout == f"enumjam {enumjam.__version__}\n"
