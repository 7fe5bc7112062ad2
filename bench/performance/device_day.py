"""A short study day in real time against each device route, with a crash in it.

For each target: `prefex session` (simulated participant) killed by SIGKILL right after its
first answer is recorded (PREFEX_FAILPOINT=learned:1), `prefex session --resume` to the end,
then `prefex validate`; all real subprocesses on the wall clock, the examples registered
through a .dist-info on the path (tests/support/device_examples.py). Targets:

- `example-exo`: the host plug-in example (examples/host-plugin) in the session's process;
- `serve example-motors`: `prefex exo serve --hardware example-motors` (the hardware-backend
  example) in its own process, the session over `tcp://` with a key;
- `serve opensourceleg`: the same with `--hardware opensourceleg:legs.yaml`, the library's
  offline Dephy and Moteus classes fed by the simulated walker (only where opensourceleg is
  installed: its own environment, numpy<2).

Printed per target: comparisons answered across the segments, the segments, the largest torque
commanded in the validation file against the limit, telemetry samples missing from it, the
wall time, and for a served device the loop lateness line `exo serve` logs when it stops.

    python -m bench.performance.device_day --quick  # 2 comparisons of 1 s trials, not 4 of 3 s
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from prefex_cli.exo.link.auth import write_key_file
from prefex_cli.log.chain import read_chain
from prefex_cli.log.reader import read_session
from tests.support.device_examples import (
    HARDWARE_BACKEND,
    HOST_PLUGIN,
    example_environment,
    registered,
)

LEGS = """\
offline: true
walker: true
legs:
  right: {actuator: DephyActuator, gear_ratio: 9.0, encoder: walker}
  left: {actuator: MoteusActuator, can_id: 2, gear_ratio: 9.0, direction: -1, encoder: walker}
"""


def protocol(comparisons: int, trial_s: float) -> str:
    return f"""\
name: device-day
batch: {{size: 8}}
comparisons: {comparisons}
timing: {{trial_s: {trial_s}, gap_s: 0.5, answer_s: 0.5}}
familiarization: {{duration_s: 1.0}}
validation: {{groups: [peak_torques], repeats: 1}}
learning: {{prior_samples: 2000}}
"""


def _prefex(
    env: dict[str, str], cwd: Path, *args: str | Path, failpoint: str | None = None
) -> subprocess.CompletedProcess[str]:
    run_env = dict(env)
    if failpoint:
        run_env["PREFEX_FAILPOINT"] = failpoint
    return subprocess.run(
        [sys.executable, "-m", "prefex_cli", *map(str, args)],
        capture_output=True,
        text=True,
        env=run_env,
        cwd=cwd,
        timeout=600,
    )


def day(folder: Path, env: dict[str, str], exo: list[str], proto: Path) -> dict[str, Any]:
    sim = ["--participant", "sim:linear", "--sim-seed", "2", "--seed", "3"]
    first, second, checked = folder / "s.mcap", folder / "s-2.mcap", folder / "v.mcap"
    start = time.monotonic()
    crashed = _prefex(env, folder, "session", "-p", proto, *exo, *sim, "--out", first,
                      failpoint="learned:1")  # fmt: skip
    resumed = _prefex(env, folder, "session", "--resume", first, "--out", second)
    validated = _prefex(env, folder, "validate", second, "--out", checked)
    elapsed = time.monotonic() - start
    for run, expected in ((crashed, -9), (resumed, 0), (validated, 0)):
        if run.returncode != expected:
            raise SystemExit(f"{run.args[3:5]}: exit {run.returncode}\n{run.stderr}")
    chain = read_chain(second)
    validation = read_session(checked)
    telemetry = validation.telemetry
    steps = np.rint(np.diff(telemetry.time_s) * 500.0)
    return {
        "crash_exit": crashed.returncode,
        "answers": [record.comparison for record in chain.learning],
        "segments": len(chain.segments),
        "device": validation.metadata.exo.device["name"],
        "torque_max_nm": round(float(np.abs(telemetry.torque_command_nm).max()), 4),
        "torque_limit_nm": validation.metadata.exo.device["torque_limit_nm"],
        "missing_samples": int(np.clip(steps - 1, 0, None).sum()),
        "wall_s": round(elapsed, 1),
    }


def served(
    folder: Path, env: dict[str, str], hardware: str, proto: Path, key: Path
) -> dict[str, Any]:
    server = subprocess.Popen(
        [sys.executable, "-m", "prefex_cli", "exo", "serve", "--key-file", str(key),
         "--protocol", str(proto), "--hardware", hardware],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=folder,
    )  # fmt: skip
    assert server.stdout is not None and server.stderr is not None
    line = server.stdout.readline()
    match = re.fullmatch(r"listening on (tcp://\S+)\n", line)
    if match is None:
        server.kill()
        raise SystemExit(f"exo serve --hardware {hardware}: {line!r} {server.stderr.read()}")
    server.stderr.readline()  # the start-up line: the loop runs
    try:
        figures = day(folder, env, ["--exo", match.group(1), "--key-file", str(key)], proto)
    finally:
        server.send_signal(signal.SIGINT)
        _, stderr = server.communicate(timeout=30)
    figures["loop"] = stderr.strip().splitlines()[-1]
    # one per session, resume and validation; more: the host reconnected after a lost link
    figures["host_connections"] = stderr.count("] authenticated ")
    figures["faults"] = [line for line in stderr.splitlines() if "fault:" in line]
    return figures


def run(quick: bool) -> dict[str, Any]:
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="prefex-device-day-") as tmp:
        root = Path(tmp)
        site = root / "site"
        registered(site, HOST_PLUGIN)
        registered(site, HARDWARE_BACKEND)
        env = example_environment(site)
        proto = root / "day.yaml"
        proto.write_text(protocol(2, 1.0) if quick else protocol(4, 3.0), encoding="utf-8")
        key = write_key_file(root / "lab.key")
        targets: list[tuple[str, Any]] = [
            ("example-exo", lambda f: day(f, env, ["--exo", "example-exo"], proto)),
            ("serve example-motors", lambda f: served(f, env, "example-motors", proto, key)),
        ]
        if importlib.util.find_spec("opensourceleg") is not None:
            legs = root / "legs.yaml"
            legs.write_text(LEGS, encoding="utf-8")
            targets.append(
                (
                    "serve opensourceleg",
                    lambda f: served(f, env, f"opensourceleg:{legs}", proto, key),
                )
            )
        for name, target in targets:
            folder = root / name.replace(" ", "-")
            folder.mkdir()
            results[name] = target(folder)
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="2 comparisons of 1 s trials")
    args = parser.parse_args()
    results = run(args.quick)
    print("device day: session killed after answer 1, --resume, validate; real time")
    for name, figures in results.items():
        print(
            f"  {name:<22} answers {figures['answers']} in {figures['segments']} segments, "
            f"torque max {figures['torque_max_nm']:.3f} / {figures['torque_limit_nm']:g} Nm, "
            f"{figures['missing_samples']} samples missing, {figures['wall_s']:.1f} s "
            f"({figures['device']})"
        )
        if "loop" in figures:
            print(f"  {'':<22} {figures['loop']}")
            print(
                f"  {'':<22} host connections {figures['host_connections']} (3: none lost), "
                f"faults logged {len(figures['faults'])}"
            )
    print(json.dumps(results))


if __name__ == "__main__":
    main()
