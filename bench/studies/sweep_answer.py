"""The example sweep's answer, as the evaluation page shows it: top-1 after every comparison.

    python -m bench.studies.sweep_answer            # the example sweep, 100 participants a cell
    python -m bench.studies.sweep_answer --quick    # 10 participants a cell

runs the real ``prefex sweep protocols/ramella2024-sweep.yaml --out DIR --serial`` (one core,
in a fresh temporary DIR unless ``--out`` names one; the command's progress goes to stderr) and
ends with one JSON line read from the sweep's own ``summary.json``, nothing computed again:
per cell (participant model x stop rule), top-1 and mean regret after every comparison with
the standard errors the sweep reports, the comparisons walked, the learner's reward model and
stopping rule as the cell ran them (its ``cells/KEY/cell.json``), and the comparisons at which
the cell's mean top-1 reaches the sweep's target with its 95 % interval (``comparisons`` null:
not reached within the comparisons walked; ``ci95`` high null: beyond them); then the wall
seconds of the command and the participant runs it computed.

``--out DIR`` keeps the sweep's folder (cells already in it are not computed again, so the
wall seconds then time only the new ones). ``--participants N`` runs the sweep with N
participants per cell (the command's own ``--participants``); ``--sweep FILE`` another sweep
file (the tests use a tiny one).

:func:`table` builds the evaluation page's table of a result file from these figures
(bench/results/sweep.json carries it; tests/test_docs.py checks it is the figures' table).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = "protocols/ramella2024-sweep.yaml"
QUICK_PARTICIPANTS = 10


def run_sweep(sweep_file: str, out: Path, participants: int | None) -> float:
    """Run ``prefex sweep SWEEP --out OUT --serial`` in the repository (its output to stderr):
    its wall seconds."""
    command = [sys.executable, "-m", "prefex_cli", "sweep", sweep_file, "--out", str(out)]
    command.append("--serial")
    if participants is not None:
        command += ["--participants", str(participants)]
    started = time.perf_counter()
    done = subprocess.run(command, cwd=REPO, stdout=sys.stderr, stderr=sys.stderr, check=False)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        raise SystemExit(f"prefex sweep failed (exit {done.returncode})")
    return wall


def cell_name(values: dict[str, Any]) -> str:
    """A cell's key in the figures: its axis values in the sweep's order, ``linear, none``."""
    return ", ".join(
        json.dumps(value, sort_keys=True) if isinstance(value, (dict, list)) else str(value)
        for value in values.values()
    )


def answer(out: Path, wall_s: float) -> dict[str, Any]:
    """The figures of the sweep in ``out``, read from its summary.json as the sweep wrote them."""
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    cells = {}
    for cell in summary["cells"]:
        steps = cell["per_comparison"]
        cell_file = out / "cells" / cell["key"] / "cell.json"
        settings = json.loads(cell_file.read_text(encoding="utf-8"))["settings"]
        cells[cell_name(cell["values"])] = {
            "label": cell["label"],
            "values": cell["values"],
            "learner_model": settings["model"],
            "stop_rule": settings["stop"],
            "participants": cell["participants"],
            "comparisons_walked": cell["comparisons_walked"],
            "target": cell["target"],
            "top1": [step["top1"] for step in steps],
            "regret": [step["regret"] for step in steps],
        }
    return {
        "sweep": summary["sweep"],
        "sweep_file": summary["source"],
        "participants_per_cell": summary["participants_per_cell"],
        "seed": summary["seed"],
        "target": {key: summary["target"][key] for key in ("metric", "value")},
        "axes": summary["axes"],
        "cells": cells,
        "wall_s": round(wall_s, 1),
        "participant_runs": sum(cell["participants"] for cell in summary["cells"]),
    }


NAMES = {"linear": "linear", "ideal": "ideal-point", "mixed": "mixed (half of each)"}


def _reach(target: dict[str, Any]) -> str:
    """``17 (10 to 22)``, ``17 (10 to beyond 30)`` or ``not within 30``."""
    if target["comparisons"] is None:
        return f"not within {target['within']}"
    low, high = target["ci95"]
    top = high if high is not None else f"beyond {target['within']}"
    return f"{target['comparisons']} ({low} to {top})"


def table(figures: dict[str, Any]) -> dict[str, Any]:
    """The page's table: one row a cell, its answer and its figures after the last comparison."""
    target = figures["target"]
    rows = []
    for cell in figures["cells"].values():
        values = list(cell["values"].values())
        model = NAMES.get(str(values[0]), str(values[0]))
        rest = ", ".join(str(value) for value in values[1:])
        rows.append(
            [
                model,
                rest,
                _reach(cell["target"]),
                cell["comparisons_walked"],
                cell["top1"][-1],
                cell["regret"][-1],
            ]
        )
    axes = list(figures["axes"])
    return {
        "columns": [
            "participants",
            ", ".join(axes[1:]) or "cell",
            f"comparisons to {target['metric']} >= {target['value']} (95 % interval)",
            "comparisons walked (SE)",
            "top-1 at the end (SE)",
            "mean regret at the end (SE)",
        ],
        "rows": rows,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=Path, default=None, help=f"the sweep file ({EXAMPLE})")
    parser.add_argument("--participants", type=int, default=None, help="per cell (the file's)")
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_PARTICIPANTS} per cell")
    parser.add_argument("--out", type=Path, default=None, help="the sweep's folder (kept)")
    args = parser.parse_args(argv)
    participants = QUICK_PARTICIPANTS if args.quick else args.participants
    sweep_file = EXAMPLE if args.sweep is None else str(args.sweep.resolve())
    if args.out is not None:
        wall = run_sweep(sweep_file, args.out, participants)
        figures = answer(args.out, wall)
    else:
        with tempfile.TemporaryDirectory(prefix="prefex-sweep-") as folder:
            wall = run_sweep(sweep_file, Path(folder), participants)
            figures = answer(Path(folder), wall)
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
