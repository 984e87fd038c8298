"""`airsurv-opt bench estimation` (wired by cli.py from the family registry)."""

from __future__ import annotations

from pathlib import Path

import typer


def bench(
    out_dir: Path = typer.Option(Path("benchmarks/results"), "--out", help="Folder for estimation.md / .json."),
    repeats: int = typer.Option(50, "--repeats", min=1, help="Timed calls per case (IMM: 10×)."),
) -> None:
    """Speed of the estimation core: predictive PCRLB (H=3, 1000 candidates) and one IMM update of 10 tracks."""
    from rich.console import Console
    from rich.table import Table

    from airsurv_opt.benchmarks.estimation import run_estimation_benchmark

    res = run_estimation_benchmark(out_dir=out_dir, repeats=repeats)
    table = Table(title="bench estimation")
    for col in ("case", "median ms", "min ms", "target ms", "pass"):
        table.add_column(col)
    for r in res["rows"]:
        table.add_row(r["case"], f"{r['median_ms']:.3f}", f"{r['min_ms']:.3f}", f"< {r['target_ms']:g}",
                      "yes" if r["pass"] else "NO")
    Console().print(table)
    Console().print(f"tables written to {res['out']}/estimation.md and estimation.json")


app = None  # no command group: the estimation core is a library, measured by ``bench estimation``
BENCHES = {"estimation": bench}
