"""Benchmark of prefex sweep's scaling (issue 18, item 5).

One cell of the paper's protocol (linear participants, beta 5, 12 comparisons), ``--participants``
participants in chunks of ``--chunk``, run five ways on the same chunks:

- serially in this process (sweep.runners.SerialRunner);
- serially in one plain process started fresh, in the environment this benchmark started
  with (a subprocess: nothing a Dask cluster started here changed can reach it): the baseline
  the clusters are measured against;
- on prefex's Dask LocalCluster (sweep.runners.local_cluster) of 1 and of 2 single-threaded
  worker processes (DaskRunner);
- on 2 plain local processes (concurrent.futures with spawned workers, one BLAS thread each):
  the baseline of Dask's overhead.

Dask's default worker environment sets MALLOC_TRIM_THRESHOLD_=65536, with which the learner
runs several times slower, and its nanny writes it into this process's environment, where the
plain processes started after the clusters inherited it: both Dask and the baseline were
handicapped, and their ratio hid it. prefex's local cluster leaves it out and restores the
environment; this benchmark says whether the environment is still clean after the clusters.

Clusters and pools are started and warmed up (every worker imports prefex and runs one
participant) before the clock starts: the figures are the steady-state throughput, and the
start-up is printed apart. Each way runs ``--repeats`` times, interleaved; the best run counts
(the machine's other load only ever slows a run). Every way must give the same rows.

Targets: 2 Dask workers >= 1.7x one plain process, and >= 1.7x one Dask worker; Dask's
overhead <= 10 % against plain processes. The work is CPU-bound: on a shared machine the
figures move with the other load (the load average is printed with them).

    python -m bench.performance.sweep_scaling [--quick] [--participants 24] [--chunk 2]
                                              [--repeats 2]

The last line is one JSON object with the throughputs (participants per second), the speed-up,
the overhead and the start-up times.
"""

from __future__ import annotations

import os

# One BLAS thread in this process too (the serial way), set before numpy loads, as the prefex
# command does: a second thread only spins on these small matrices.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import hashlib
import json
import logging
import subprocess
import sys
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context

import numpy as np
from distributed import Client, LocalCluster

from prefex_cli.protocol import ProtocolSpec
from prefex_cli.simulate import SimulationConfig
from prefex_cli.sweep.rows import ChunkRows, run_chunk
from prefex_cli.sweep.runners import DaskRunner, Runner, SerialRunner, Task, local_cluster

#: The environment this benchmark started with (importing Dask changes none of it): the fresh
#: plain process's.
CLEAN_ENVIRON = dict(os.environ)


class PoolRunner:
    """Chunks on plain local processes: the baseline Dask is measured against."""

    description = "plain local processes"

    def __init__(self, pool: ProcessPoolExecutor) -> None:
        self.pool = pool

    def run(
        self, work: Sequence[tuple[Task, SimulationConfig]]
    ) -> Iterator[tuple[Task, ChunkRows]]:
        futures = {
            self.pool.submit(run_chunk, config, task.start, task.stop): task
            for task, config in work
        }
        for future in as_completed(futures):
            yield futures[future], future.result()


def work(participants: int, chunk: int) -> list[tuple[Task, SimulationConfig]]:
    config = SimulationConfig(
        protocol=ProtocolSpec(), participants=participants, beta=5.0, model_beta=None
    )
    return [
        (Task(0, start, min(start + chunk, participants)), config)
        for start in range(0, participants, chunk)
    ]


def timed(
    runner: Runner, tasks: list[tuple[Task, SimulationConfig]]
) -> tuple[float, list[ChunkRows]]:
    started = time.perf_counter()
    rows = sorted(runner.run(tasks), key=lambda pair: pair[0].start)
    return time.perf_counter() - started, [r for _, r in rows]


def digest(rows: list[ChunkRows]) -> str:
    """One hash of every chunk's rows (what "the same rows" compares, across processes)."""
    h = hashlib.sha256()
    for chunk in rows:
        h.update(repr(chunk.preference).encode())
        h.update(np.ascontiguousarray(chunk.stopped_at).tobytes())
        for name in sorted(chunk.traces):
            h.update(name.encode())
            h.update(np.ascontiguousarray(chunk.traces[name]).tobytes())
    return h.hexdigest()


def cluster(workers: int) -> tuple[LocalCluster, Client, float]:
    started = time.perf_counter()
    made = local_cluster(LocalCluster, workers)
    client = Client(made)
    return made, client, time.perf_counter() - started


def plain_process(participants: int, chunk: int) -> tuple[float, str]:
    """(wall time, rows digest) of the serial run in a fresh process, clean environment."""
    done = subprocess.run(
        [
            *(sys.executable, "-m", "bench.performance.sweep_scaling", "--plain-process"),
            *("--participants", str(participants), "--chunk", str(chunk)),
        ],
        env=CLEAN_ENVIRON,
        capture_output=True,
        text=True,
        timeout=3600,
        check=True,
    )
    result = json.loads(done.stdout.splitlines()[-1])
    return float(result["wall_s"]), str(result["digest"])


def _plain_process_main(participants: int, chunk: int) -> None:
    """In the fresh process: warm up, then time the serial run; one JSON line."""
    runner = SerialRunner()
    warm_up(runner, 1)
    wall, rows = timed(runner, work(participants, chunk))
    print(json.dumps({"wall_s": wall, "digest": digest(rows)}))


def warm_up(runner: Runner, workers: int) -> None:
    """Every worker imports prefex and runs one participant."""
    list(runner.run(work(workers, 1)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=24)
    parser.add_argument("--chunk", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--quick", action="store_true", help="8 participants, 1 repeat")
    parser.add_argument("--plain-process", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.plain_process:
        _plain_process_main(args.participants, args.chunk)
        return
    logging.getLogger("distributed").setLevel(logging.ERROR)
    if args.quick:
        args.participants, args.repeats = 8, 1
    tasks = work(args.participants, args.chunk)

    startup = {}
    cluster1, client1, startup["dask_1"] = cluster(1)
    cluster2, client2, startup["dask_2"] = cluster(2)
    clean = dict(os.environ) == CLEAN_ENVIRON
    started = time.perf_counter()
    pool = ProcessPoolExecutor(max_workers=2, mp_context=get_context("spawn"))
    runners: dict[str, Runner] = {
        "serial": SerialRunner(),
        "dask_1": DaskRunner(client1, "1 Dask worker"),
        "dask_2": DaskRunner(client2, "2 Dask workers"),
        "processes_2": PoolRunner(pool),
    }
    warm_up(runners["processes_2"], 2)
    startup["processes_2"] = time.perf_counter() - started
    warm_up(runners["dask_1"], 1)
    warm_up(runners["dask_2"], 2)
    warm_up(runners["serial"], 1)

    best: dict[str, float] = {}
    reference: str | None = None
    identical = True
    try:
        for repeat in range(args.repeats):
            for name in ("plain_1", *runners):
                if name == "plain_1":
                    wall, rows_digest = plain_process(args.participants, args.chunk)
                else:
                    wall, rows = timed(runners[name], tasks)
                    rows_digest = digest(rows)
                best[name] = min(best.get(name, wall), wall)
                reference = reference or rows_digest
                identical &= rows_digest == reference
                print(f"repeat {repeat + 1} {name:12s} {wall:7.2f} s", flush=True)
    finally:
        pool.shutdown()
        for client, made in ((client1, cluster1), (client2, cluster2)):
            client.close()
            made.close()

    rate = {name: args.participants / wall for name, wall in best.items()}
    speedup = rate["dask_2"] / rate["dask_1"]
    over_plain = rate["dask_2"] / rate["plain_1"]
    overhead = best["dask_2"] / best["processes_2"] - 1.0
    per_worker = rate["dask_2"] / 2
    print()
    print(
        f"{args.participants} participants (paper protocol, 12 comparisons), chunks of "
        f"{args.chunk}, best of {args.repeats}, load average {os.getloadavg()[0]:.1f}"
    )
    print(f"{'way':31s} {'participants/s':>15s} {'start-up s':>11s}")
    labels = {
        "serial": "serial (this process)",
        "plain_1": "1 plain process (fresh, clean)",
        "dask_1": "Dask LocalCluster, 1 worker",
        "dask_2": "Dask LocalCluster, 2 workers",
        "processes_2": "2 plain local processes",
    }
    for name, label in labels.items():
        up = f"{startup[name]:11.2f}" if name in startup else f"{'':11s}"
        print(f"{label:31s} {rate[name]:15.3f} {up}")
    print(f"2 Dask workers / 1 plain process: {over_plain:.2f}x (target >= 1.7x)")
    print(f"2 Dask workers / 1 Dask worker: {speedup:.2f}x (target >= 1.7x)")
    print(f"Dask overhead against plain processes: {100 * overhead:+.1f} % (target <= 10 %)")
    print(f"rows identical in every way: {identical}")
    print(f"this process's environment unchanged by the clusters: {clean}")
    print(f"expected on 64 cores at this per-worker rate: {64 * per_worker:.0f} participants/s")
    print(
        json.dumps(
            {
                "participants": args.participants,
                "chunk": args.chunk,
                "rate_per_s": {k: round(v, 4) for k, v in rate.items()},
                "speedup_2_over_1": round(speedup, 3),
                "speedup_2_over_plain_1": round(over_plain, 3),
                "environment_clean": clean,
                "dask_overhead": round(overhead, 4),
                "startup_s": {k: round(v, 2) for k, v in startup.items()},
                "identical": identical,
                "per_worker_rate_per_s": round(per_worker, 4),
            }
        )
    )


if __name__ == "__main__":
    main()
