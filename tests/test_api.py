"""The Python API: the examples of docs/api.md run as written (from a scratch directory), the float
views equal the stored decimal strings, and `enumjam.jam` returns exactly what the CLI prints."""
import json
import re
import subprocess
import sys
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

import enumjam
from enumjam.errors import EnumjamError

ROOT = Path(__file__).resolve().parents[1]


def code_blocks(md: Path) -> list:
    return re.findall(r"```python\n(.*?)```", md.read_text(), flags=re.DOTALL)


def test_docs_api_examples_run(tmp_path, monkeypatch, capsys):
    pytest.importorskip("pandas")
    blocks = code_blocks(ROOT / "docs" / "api.md")
    assert len(blocks) >= 5
    monkeypatch.chdir(tmp_path)          # nothing may depend on the working directory
    ns = {}
    for i, code in enumerate(blocks):
        exec(compile(code, f"docs/api.md block {i + 1}", "exec"), ns)  # noqa: S102 - our own documentation
    out = capsys.readouterr().out
    assert "Catalog(pbc N=4: 3 packings" in out and "EnumjamError:" in out


@pytest.mark.parametrize("bc,n", [("pbc", 4), ("fxw", 4), ("flw", 6)])
def test_float_views_are_the_stored_decimals(bc, n):
    cat = enumjam.load_catalog(bc, n)
    doc = json.loads(Path(cat.path).read_text())
    assert len(cat) == len(doc["packings"])
    for p, e in zip(cat, doc["packings"]):
        assert p.phi_J == float(Decimal(e["phi_J"])) and p.phi_J_str == e["phi_J"]
        assert p.phi_at_target == float(Decimal(e["phi_at_target"]))
        want = np.array([[float(Decimal(v)) for v in row] for row in e["positions"]])
        assert p.positions.dtype == np.float64 and np.array_equal(p.positions, want)
        assert p.n_contacts == e["n_contacts"] and p.raw == e


def test_load_catalog_by_name_and_path_and_errors(tmp_path):
    a = enumjam.load_catalog("fxw", 4)
    b = enumjam.load_catalog("fxw/N4")
    c = enumjam.load_catalog(a.path)
    assert [p.id for p in a] == [p.id for p in b] == [p.id for p in c]
    with pytest.raises(EnumjamError, match="not found"):
        enumjam.load_catalog("fxw", 5)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(EnumjamError, match="corrupt"):
        enumjam.load_catalog(bad)


def test_dataframe_rows_are_the_packings():
    pd = pytest.importorskip("pandas")
    cat = enumjam.load_catalog("pbc", 6)
    df = cat.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == len(cat)
    assert df["phi_J"].dtype == np.float64
    assert df.loc[cat[0].id, "phi_J"] == cat[0].phi_J
    assert df["count"].sum() == sum(p.count for p in cat)


def test_jam_returns_what_the_cli_prints():
    rec = enumjam.jam(bc="fxw", n=4, seed=1)
    r = subprocess.run([sys.executable, "-m", "enumjam", "jam", "--bc", "fxw", "--n", "4", "--seed", "1", "--json"],
                       check=False, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    cli = json.loads(r.stdout)
    rec.pop("seconds")
    cli.pop("seconds")
    assert rec == cli


def test_jam_record_reads_as_attributes_and_takes_bc_n_positionally():
    rec = enumjam.jam("pbc", 4, seed=2, protocol="discover")
    assert rec.ok and rec.seconds == rec["seconds"] > 0
    assert rec.bc == "pbc" and rec.n == 4 and rec.pressure == pytest.approx(1e-7, rel=1e-4)
    with pytest.raises(AttributeError):
        rec.no_such_field


def test_api_bad_input_is_an_enumjam_error():
    with pytest.raises(EnumjamError, match="--n"):
        enumjam.jam(bc="pbc", n="four")
    with pytest.raises(EnumjamError, match="json"):
        enumjam.jam(bc="pbc", n=4, json=True)
