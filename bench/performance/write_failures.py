"""Write-failure benchmark: every writing command under file-size limits and on full disks.

``python -m bench.performance.write_failures`` runs ``prefex session``, ``session --resume``,
``validate`` and ``analyze`` (real subprocesses, the acceptance protocol on the virtual clock) under
10 file-size limits (RLIMIT_FSIZE in the child) and on 3 full file systems (a tmpfs of that size
in a private mount namespace where the machine allows, else the writer's ENOSPC failpoint:
the table says which). For each run it counts tracebacks (the target is 0), checks that a
failure is one ``Error:`` line, then goes on as the line says (resume, validate or analyze
again without the fault, the files moved off a full disk first) and checks that the result
is the uninterrupted run's: the same answers, the same validation, the same analysis.
The session has 12 comparisons (a file of about 10 MB, so every limit falls inside it);
``--quick``: 4 comparisons, 3 limits and 1 disk size. Prints a table and ends with one line of
JSON.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from prefex_cli.log.chain import read_chain
from prefex_cli.log.reader import read_session
from prefex_cli.records.events import SessionEnd
from tests.support.study_day import FAST_PROTOCOL, SEEDS, Run, prefex
from tests.support.write_faults import can_mount, on_full_disk, with_file_size_limit

LIMITS_KB = (8, 16, 64, 200, 500, 1_000, 2_000, 4_000, 6_000, 9_000)
DISKS_KB = (64, 1_000, 6_000)
QUICK_LIMITS_KB = (16, 200, 2_000)
QUICK_DISKS_KB = (1_000,)
COMMANDS = ("session", "resume", "validate", "analyze")


@dataclass
class Case:
    command: str
    fault: str  # "limit 200 kB" or "disk 1000 kB"
    outcome: str = ""  # "one line", "finished", or what went wrong
    traceback: bool = False
    same: bool = False  # going on as the line said gave the uninterrupted result
    line: str = ""


@dataclass(frozen=True)
class Reference:
    protocol: Path
    session: Path
    crashed: Path  # the session killed after its first answer (what --resume continues)
    answers: list[Any]
    validation: Any
    analysis: Any


def _answers(path: Path) -> list[Any]:
    chain = read_chain(path)
    return (
        [(a.comparison, a.pair, str(a.answer)) for a in chain.answers()] if chain.complete else []
    )


def _validation(path: Path) -> Any:
    ends = [e.data for e in read_session(path, telemetry=False).events]
    return [e.validation for e in ends if isinstance(e, SessionEnd)]


def _analysis(folder: Path) -> Any:
    summary = json.loads((folder / "summary.json").read_text())
    return json.dumps({"subjects": summary["subjects"], "group": summary["group"]}, sort_keys=True)


def _session_args(protocol: Path, out: Path) -> list[str | Path]:
    return ["session", "-p", protocol, "--subject", "B1", *SEEDS, "--fast", "-o", out]


def _reference(root: Path, comparisons: int) -> Reference:
    protocol = root / "p.yaml"
    protocol.write_text(FAST_PROTOCOL.replace("comparisons: 4", f"comparisons: {comparisons}"))
    session = root / "ref.mcap"
    assert prefex(*_session_args(protocol, session)).returncode == 0
    crashed = root / "crashed.mcap"
    assert prefex(*_session_args(protocol, crashed), failpoint="learned:1").killed
    (root / "crashed.mcap.lock").unlink(missing_ok=True)
    validation = root / "ref-v.mcap"
    done = prefex("validate", session, "--seed", "3", "--out", validation)
    assert done.returncode == 0, done.stderr
    report = root / "ref-report"
    assert prefex("analyze", session, "--out", report).returncode == 0
    return Reference(
        protocol, session, crashed, _answers(session), _validation(validation), _analysis(report)
    )


def _finish(folder: Path) -> list[Any]:
    """Resume the session in ``folder`` to its end (as the Error line says); its answers."""
    segments = sorted(folder.glob("s*.mcap"), key=lambda p: len(p.name))
    if not segments:
        return []
    out = folder / f"s-{len(segments) + 1}.mcap"
    run = prefex("session", "--resume", segments[-1], "--out", out)
    if run.returncode != 0 and "nothing to resume" not in run.stderr:
        return []
    return _answers(out if out.exists() else segments[-1])


def _faulty(
    fault: tuple[str, int], work: Path, args: Callable[[Path], list[str | Path]]
) -> tuple[Run, Path]:
    """Run ``args(folder)`` under the fault; the folder holding what it wrote."""
    kind, size_kb = fault
    if kind == "limit":
        folder = work / "out"
        folder.mkdir(parents=True, exist_ok=True)
        return with_file_size_limit(size_kb * 1000, *args(folder)), folder
    disk, moved = work / "disk", work / "moved"
    return on_full_disk(size_kb * 1000, disk, moved, *args(disk)), moved


def _case(command: str, fault: tuple[str, int], ref: Reference, work: Path) -> Case:
    case = Case(command, f"{fault[0]} {fault[1]:,} kB")
    work.mkdir(parents=True)
    if command == "session":
        run, folder = _faulty(fault, work, lambda f: _session_args(ref.protocol, f / "s.mcap"))
        if run.returncode == 1 and not any(folder.glob("s*.mcap")):  # nothing recorded
            assert prefex(*_session_args(ref.protocol, folder / "s.mcap")).returncode == 0
        case.same = _finish(folder) == ref.answers
    elif command == "resume":
        source = work / "src"
        source.mkdir()
        shutil.copyfile(ref.crashed, source / "s.mcap")
        run, folder = _faulty(
            fault,
            work,
            lambda f: ["session", "--resume", source / "s.mcap", "--out", f / "s-2.mcap"],
        )
        for path in folder.glob("s-2*.mcap"):  # the new segment joins its session's folder
            shutil.move(str(path), source / path.name)
        case.same = _finish(source) == ref.answers
    elif command == "validate":
        run, folder = _faulty(
            fault, work, lambda f: ["validate", ref.session, "--seed", "3", "--out", f / "v.mcap"]
        )
        again = work / "v-2.mcap"
        redo = prefex("validate", ref.session, "--seed", "3", "--out", again)
        case.same = redo.returncode == 0 and _validation(again) == ref.validation
        if run.returncode == 0:
            case.same = case.same and _validation(folder / "v.mcap") == ref.validation
    else:
        run, folder = _faulty(
            fault, work, lambda f: ["analyze", ref.session, "--out", f / "report"]
        )
        again = work / "report-2"
        redo = prefex("analyze", ref.session, "--out", again)
        case.same = redo.returncode == 0 and _analysis(again) == ref.analysis
    case.traceback = "Traceback" in run.stderr
    lines = [line for line in run.stderr.splitlines() if not line.startswith("Warning: ")]
    if run.returncode == 0:
        case.outcome = "finished"
    elif run.returncode == 1 and len(lines) == 1 and lines[0].startswith("Error: "):
        case.outcome, case.line = "one line", lines[0]
    else:
        case.outcome, case.line = f"exit {run.returncode}", " / ".join(lines)[-200:]
    return case


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="4 comparisons, 3 limits and 1 disk size"
    )
    options = parser.parse_args()
    limits = QUICK_LIMITS_KB if options.quick else LIMITS_KB
    disks = QUICK_DISKS_KB if options.quick else DISKS_KB
    faults = [("limit", k) for k in limits] + [("disk", k) for k in disks]
    started = time.monotonic()
    cases: list[Case] = []
    with tempfile.TemporaryDirectory(prefix="prefex-write-failures-") as folder:
        root = Path(folder)
        ref = _reference(root, 4 if options.quick else 12)
        for command in COMMANDS:
            for number, fault in enumerate(faults):
                case = _case(command, fault, ref, root / f"{command}-{number}")
                cases.append(case)
                print(
                    f"{case.command:<9} {case.fault:<16} {case.outcome:<10} "
                    f"traceback={'yes' if case.traceback else 'no ':<3} "
                    f"same={'yes' if case.same else 'NO'}  {case.line[:110]}",
                    flush=True,
                )
    failed = [c for c in cases if c.outcome == "one line"]
    result = {
        "cases": len(cases),
        "failed_in_one_line": len(failed),
        "finished": sum(c.outcome == "finished" for c in cases),
        "other": sum(c.outcome not in ("one line", "finished") for c in cases),
        "tracebacks": sum(c.traceback for c in cases),
        "same_result_after": sum(c.same for c in cases),
        "full_disk": "tmpfs" if can_mount() else "failpoint write=enospc",
        "seconds": round(time.monotonic() - started, 1),
    }
    print(
        f"{result['cases']} runs: {result['failed_in_one_line']} failed in one Error line, "
        f"{result['finished']} finished (the limit was above what they write), "
        f"{result['other']} other; {result['tracebacks']} tracebacks; "
        f"{result['same_result_after']} of {result['cases']} gave the uninterrupted result "
        f"after going on as told; full disk: {result['full_disk']}; {result['seconds']} s"
    )
    print(json.dumps(result))


if __name__ == "__main__":
    main()
