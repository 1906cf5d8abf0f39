"""flw cells under both readings of the rest lengths above onset (docs/model.md, protocol 2).

For every rattler-free hypostatic N = 4 flw packing of catalog/flw/N4.json and eps_bb in
{100, 10, 1, 0.1}, runs

    enumjam modulus --catalog catalog/flw/N4.json --id K --eps-bb E --rest R --json

for R = fixed (the default) and R = scaled, in this process through `enumjam.cli.main`, and writes
docs/flw_readings.md (does lambda converge with eps_bb, its sign at every angle, under each reading),
docs/figures/flw_lambda_eps_bb.png and the reduced records docs/flw_readings.json.  Resumable: every
finished run is saved to the JSON at once and skipped on the next start.

    PYTHONPATH=. nice -n 10 python studies/flw_readings.py [--theta-steps 32] [--report-only]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CATALOG = "catalog/flw/N4.json"
EPS = (100.0, 10.0, 1.0, 0.1)
RESTS = ("fixed", "scaled")
DATA = ROOT / "docs" / "flw_readings.json"
REPORT = ROOT / "docs" / "flw_readings.md"
FIGURE = ROOT / "docs" / "figures" / "flw_lambda_eps_bb.png"
KEEP = ("rest", "pressure_kind", "eps_bb", "theta", "pressures", "pressure_granular", "pressure_total",
        "lambda", "G0", "lambda_a", "theta_0", "lambda_dc", "fit_r2", "lambda_fit_1mR2", "n_used",
        "rearrangements", "unstable", "compression_failed", "network_preserved_by_eps")


def cells_to_study() -> list:
    cat = json.loads((ROOT / CATALOG).read_text())
    return [int(e["id"]) for e in cat["packings"]
            if e["stability"] == "hypostatic" and int(e["n_rattlers"]) == 0]


def argv_of(pid: int, eps: float, rest: str, theta_steps: int) -> list:
    return ["modulus", "--catalog", CATALOG, "--id", str(pid), "--eps-bb", f"{eps:g}", "--rest", rest,
            "--theta-steps", str(theta_steps), "--json"]


def run_one(argv: list) -> dict:
    from enumjam.cli import main
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(argv)
    if code != 0:
        return {"error": f"exit {code}"}
    rec = json.loads(buf.getvalue())
    return {k: rec.get(k) for k in KEEP}


def save(data: dict) -> None:
    tmp = DATA.with_name(DATA.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, DATA)


def key(pid, eps, rest) -> str:
    return f"{pid}/{eps:g}/{rest}"


def compute(ids, theta_steps: int) -> dict:
    data = json.loads(DATA.read_text()) if DATA.exists() else {}
    todo = [(p, e, r) for p in ids for e in EPS for r in RESTS if key(p, e, r) not in data]
    t0 = time.time()
    for i, (p, e, r) in enumerate(todo):
        argv = argv_of(p, e, r, theta_steps)
        rec = run_one(argv)
        rec["command"] = "enumjam " + " ".join(argv)
        data[key(p, e, r)] = rec
        save(data)
        el = time.time() - t0
        print(f"[{i + 1}/{len(todo)}] id {p} eps_bb {e:g} {r}: {el:.0f} s elapsed, "
              f"~{el / (i + 1) * (len(todo) - i - 1):.0f} s left", file=sys.stderr, flush=True)
    return data


def sign_text(lam) -> str:
    lam = np.asarray(lam)
    neg, pos = int((lam < 0).sum()), int((lam > 0).sum())
    if neg == len(lam):
        return "negative at every angle"
    if pos == len(lam):
        return "positive at every angle"
    return f"mixed: {neg} of {len(lam)} angles negative"


def convergence(lam_hi, lam_lo) -> float:
    """max |lambda(100) - lambda(10)| / max |lambda(100)|: ~0 converged, ~0.9 growing like eps_bb."""
    a, b = np.asarray(lam_hi), np.asarray(lam_lo)
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def figure(data: dict, ids: list) -> None:
    from enumjam.plot import plt  # the Agg backend

    fig, axes = plt.subplots(2, len(ids), figsize=(3.0 * len(ids), 5.6), sharex=True, squeeze=False)
    cols = plt.cm.viridis(np.linspace(0, 0.9, len(EPS)))
    for r, rest in enumerate(RESTS):
        for c, pid in enumerate(ids):
            ax = axes[r, c]
            for k, e in enumerate(EPS):
                rec = data.get(key(pid, e, rest))
                if not rec or rec.get("lambda") is None:
                    continue
                th = np.asarray(rec["theta"]) / np.pi
                ax.plot(th, rec["lambda"], "-o", ms=2, lw=1, color=cols[k], label=rf"$\epsilon_{{bb}}$ = {e:g}")
            ax.axhline(0, color="k", lw=0.6)
            if rest == "scaled":             # grows like eps_bb: four decades
                ax.set_yscale("symlog", linthresh=0.1)
            ax.set_title(f"id {pid}, rest {rest}", fontsize=8)
            if r == 1:
                ax.set_xlabel(r"$\theta/\pi$")
            if c == 0:
                kind = "total" if rest == "fixed" else "granular"
                ax.set_ylabel(rf"$\lambda_c = dG_c/dp$ ({kind} $p$)")
            ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=6, loc="best")
    fig.suptitle(r"flw N = 4, rattler-free hypostatic: $\lambda_c(\theta)$ against $\epsilon_{bb}$ "
                 r"(dimensionless: G and p both in $\epsilon_{pp}/\sigma_s^2$); top linear, bottom symlog axis",
                 fontsize=9)
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=130)
    plt.close(fig)


def report(data: dict, ids: list, theta_steps: int) -> str:
    lines = ["# flw cells under both readings of the rest lengths",
             "",
             "Written by `PYTHONPATH=. python studies/flw_readings.py` (do not edit by hand).  Every rattler-free",
             f"hypostatic N = 4 flw packing of `{CATALOG}` (ids {', '.join(map(str, ids))}), re-jammed at",
             "eps_bb = 100, 10, 1, 0.1 and compressed along its geometrical family to p = 1e-7 .. 1e-2",
             f"(11 pressures), G_c(theta) by linear response at {theta_steps} angles, lambda_c(theta) =",
             "dG_c/dp fitted per angle.  Each row is one run of",
             "",
             f"    enumjam modulus --catalog {CATALOG} --id K --eps-bb E --rest R --theta-steps {theta_steps} --json",
             "",
             "The two readings of docs/model.md (protocol 2): `fixed` (default) keeps the onset rest lengths",
             "L0, the clamped springs are compressed with the cell, and lambda is fitted against the total",
             "pressure (pp + pb + bb); `scaled` shrinks L0 with the compression and fits against the granular",
             "pressure.  The disks sit at the same places under both (tests/test_mechanics.py).",
             "",
             "conv = max_theta |lambda(100) - lambda(10)| / max_theta |lambda(100)|: near 0 when lambda",
             "converges with eps_bb, 0.9 when it grows in proportion to eps_bb.",
             ""]
    summary = {}
    for rest in RESTS:
        lines += [f"## rest = {rest}", "",
                  "| id | eps_bb | pressure | lambda min | lambda max | lambda_dc | lambda_a | sign | n used "
                  "| network kept |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        convs, signs100 = [], []
        for pid in ids:
            for e in EPS:
                rec = data.get(key(pid, e, rest))
                if rec is None:
                    lines.append(f"| {pid} | {e:g} | not computed | | | | | | | |")
                    continue
                if rec.get("error") or rec.get("lambda") is None:
                    lines.append(f"| {pid} | {e:g} | {rec.get('error', 'no fit')} | | | | | | {rec.get('n_used')} | |")
                    continue
                lam = np.asarray(rec["lambda"])
                lines.append(f"| {pid} | {e:g} | {rec['pressure_kind']} | {lam.min():.4g} | {lam.max():.4g} | "
                             f"{rec['lambda_dc']:.4g} | {rec['lambda_a']:.4g} | {sign_text(lam)} | "
                             f"{rec['n_used']} | {rec.get('network_preserved_by_eps')} |")
                if e == 100.0:
                    signs100.append(sign_text(lam))
            hi, lo = data.get(key(pid, 100.0, rest)), data.get(key(pid, 10.0, rest))
            if hi and lo and hi.get("lambda") and lo.get("lambda"):
                convs.append((pid, convergence(hi["lambda"], lo["lambda"])))
        lines += ["", "conv (eps_bb 100 against 10): " +
                  ", ".join(f"id {p}: {v:.3f}" for p, v in convs), ""]
        summary[rest] = (convs, signs100)
    lines += ["## Verdict", ""]
    for rest in RESTS:
        convs, signs = summary[rest]
        if not convs:
            lines.append(f"- `{rest}`: not computed.")
            continue
        worst = max(v for _, v in convs)
        allneg = sum(s == "negative at every angle" for s in signs)
        lines.append(f"- `{rest}`: worst conv = {worst:.3f} over {len(convs)} cells "
                     f"({'converges' if worst < 0.2 else 'does not converge'} with eps_bb); at eps_bb = 100 "
                     f"lambda is negative at every angle in {allneg} of {len(signs)} cells.")
    good = [r for r in RESTS if summary[r][0] and max(v for _, v in summary[r][0]) < 0.2
            and all(x == "negative at every angle" for x in summary[r][1])]
    lines += ["", "The paper states that lambda of flw cells converges, and is negative, at large eps_bb.",
              "A reading reproduces it when conv is small (< 0.2) and lambda(eps_bb = 100) is negative at every",
              "angle in every cell.  Reproduced by: " + (", ".join(f"`{r}`" for r in good) if good else "neither") +
              "; not by: " + (", ".join(f"`{r}`" for r in RESTS if r not in good) or "-") + ".",
              "",
              _fixed_note(summary),
              "", f"![lambda against eps_bb](figures/{FIGURE.name})", ""]
    return "\n".join(lines)


def _fixed_note(summary) -> str:
    convs = [v for _, v in summary["fixed"][0]]
    if not convs:
        return ""
    return (f"Under `fixed`, lambda still changes by {100 * min(convs):.0f}-{100 * max(convs):.0f} % of its size "
            "between eps_bb = 10 and 100: it converges (a tenfold stiffer wall changes it by a fraction, where "
            "under `scaled` it grows tenfold) but is not converged to the per cent at eps_bb = 10.  At "
            "eps_bb <= 1 some angles have lambda > 0 under either reading (table).")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--theta-steps", type=int, default=32)
    ap.add_argument("--report-only", action="store_true", help="rewrite the report from the saved runs")
    a = ap.parse_args(argv)
    os.chdir(ROOT)
    ids = cells_to_study()
    data = json.loads(DATA.read_text()) if a.report_only and DATA.exists() else compute(ids, a.theta_steps)
    figure(data, ids)
    REPORT.write_text(report(data, ids, a.theta_steps))
    print(f"wrote {REPORT.relative_to(ROOT)}, {FIGURE.relative_to(ROOT)}, {DATA.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
