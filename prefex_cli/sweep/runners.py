"""Running a sweep: what is left to compute, where it runs, and its rows written as they come.

The seam is :class:`Runner`: it takes chunks of work (one cell's participants [start, stop))
and yields each chunk's rows as it completes, in any order. :class:`SerialRunner` runs them in
this process; :class:`DaskRunner` on a Dask cluster (a ``LocalCluster`` started here, or the
scheduler the lab already runs). Either way the rows are the same, byte for byte: a
participant's rows depend on the cell and its index only (rows.py).
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from .. import __version__
from ..errors import PrefexError
from ..failpoints import failpoint
from ..simulate import SimulationConfig
from .rows import ChunkRows, run_chunk
from .store import SweepStore
from .sweep_file import SweepSpec, chunks

if TYPE_CHECKING:
    from distributed import Client, LocalCluster


class SweepError(PrefexError):
    """A sweep cannot run: the cluster is unreachable, runs another prefex, or a worker failed."""


@dataclass(frozen=True)
class Task:
    """Participants [start, stop) of cell ``cell`` (its index in the sweep)."""

    cell: int
    start: int
    stop: int

    @property
    def size(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True)
class SweepProgress:
    """Where a sweep stands: cells and participants done (computed now or found on disk),
    participants computed by this run and the time it took."""

    cells_done: int
    cells: int
    participants_done: int
    participants: int
    computed: int
    elapsed_s: float
    finished_cell: int | None = None  # the cell this update completed, if any

    @property
    def rate(self) -> float:
        """Participants computed per second by this run (0 before the first chunk)."""
        return self.computed / self.elapsed_s if self.computed and self.elapsed_s > 0 else 0.0

    @property
    def remaining_s(self) -> float | None:
        if self.rate == 0:
            return None
        return (self.participants - self.participants_done) / self.rate


ProgressCallback = Callable[[SweepProgress], None]


class Runner(Protocol):
    """Where chunks run. ``run`` yields each task with its rows as soon as it completes."""

    description: str

    def run(
        self, work: Sequence[tuple[Task, SimulationConfig]]
    ) -> Iterator[tuple[Task, ChunkRows]]: ...


class SerialRunner:
    """Every chunk in this process, one after the other."""

    description = "in this process"

    def run(
        self, work: Sequence[tuple[Task, SimulationConfig]]
    ) -> Iterator[tuple[Task, ChunkRows]]:
        for task, config in work:
            yield task, run_chunk(config, task.start, task.stop)


class DaskRunner:
    """Chunks as Dask tasks on ``client``'s cluster, all submitted at once (in sweep order, so
    cells finish roughly one after the other), collected as they complete."""

    def __init__(self, client: Client, description: str) -> None:
        self.client = client
        self.description = description

    def run(
        self, work: Sequence[tuple[Task, SimulationConfig]]
    ) -> Iterator[tuple[Task, ChunkRows]]:
        from distributed import as_completed

        futures = {}
        for task, config in work:
            key = f"prefex-sweep-{task.cell}-{task.start}-{task.stop}-{id(work):x}"
            future = self.client.submit(run_chunk, config, task.start, task.stop, key=key)
            futures[future] = task
        try:
            for future in as_completed(futures):
                task = futures.pop(future)
                try:
                    rows = future.result()
                except Exception as exc:
                    raise SweepError(
                        f"a worker failed on cell {task.cell + 1}, participants "
                        f"{task.start}-{task.stop - 1}: {type(exc).__name__}: {exc}"
                    ) from exc
                yield task, rows
        finally:
            if futures:
                self.client.cancel(list(futures))


@dataclass
class SweepOutcome:
    """A finished sweep: each cell's rows (sweep order), and how much was computed now."""

    spec: SweepSpec
    rows: list[ChunkRows]
    computed: int
    reused: int
    elapsed_s: float
    notices: list[str] = field(default_factory=list)


def plan(spec: SweepSpec, store: SweepStore) -> list[Task]:
    """The chunks not yet on disk, cell by cell; each cell's folder and cell.json prepared."""
    tasks = []
    for cell in spec.cells:
        store.prepare(cell)
        covered: set[int] = set()
        for start, stop in store.done(cell):
            covered.update(range(start, stop))
        missing = [index for index in range(cell.participants) if index not in covered]
        tasks += [Task(cell.index, start, stop) for start, stop in chunks(missing, spec.chunk)]
    return tasks


def participants_on_disk(spec: SweepSpec, store: SweepStore) -> int:
    """The participant runs of the sweep's cells already in the folder."""
    total = 0
    for cell in spec.cells:
        covered: set[int] = set()
        for start, stop in store.done(cell):
            covered.update(range(start, min(stop, cell.participants)))
        total += len(covered)
    return total


def run_sweep(
    spec: SweepSpec,
    store: SweepStore,
    runner: Runner,
    progress: ProgressCallback | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> SweepOutcome:
    """Compute every missing chunk on ``runner``, write each as it arrives, then the table of
    all rows (results.parquet). Interrupted, it leaves every finished chunk on disk."""
    tasks = plan(spec, store)
    store.write_json("sweep.json", spec.to_dict())
    pending = {cell.index: 0 for cell in spec.cells}
    for task in tasks:
        pending[task.cell] += 1
    total = sum(cell.participants for cell in spec.cells)
    to_compute = sum(task.size for task in tasks)
    state = {"cells": sum(1 for count in pending.values() if count == 0), "computed": 0}
    started = clock()

    def report(finished: int | None = None) -> None:
        if progress is not None:
            computed = state["computed"]
            progress(
                SweepProgress(
                    cells_done=state["cells"],
                    cells=len(spec.cells),
                    participants_done=total - to_compute + computed,
                    participants=total,
                    computed=computed,
                    elapsed_s=clock() - started,
                    finished_cell=finished,
                )
            )

    report()
    work = [(task, spec.cells[task.cell].config) for task in tasks]
    for task, rows in runner.run(work):
        if rows.prefex != __version__:
            raise SweepError(
                f"the workers run prefex {rows.prefex} and this is prefex {__version__}: "
                "install the same version on the cluster"
            )
        store.write_chunk(spec.cells[task.cell], rows)
        failpoint("sweep:chunk")
        state["computed"] += task.size
        pending[task.cell] -= 1
        if pending[task.cell] == 0:
            state["cells"] += 1
        report(task.cell if pending[task.cell] == 0 else None)
    rows_by_cell = [store.read_cell(cell) for cell in spec.cells]
    store.write_results(spec, rows_by_cell)
    return SweepOutcome(
        spec=spec,
        rows=rows_by_cell,
        computed=to_compute,
        reused=total - to_compute,
        elapsed_s=clock() - started,
        notices=list(store.notices),
    )


# -- Dask clusters ---------------------------------------------------------------------------


class DaskCluster:
    """A client on a cluster: a LocalCluster of ``workers`` single-threaded processes started
    here (``scheduler`` None), or the scheduler at ``scheduler``. Use as a context manager."""

    def __init__(
        self, scheduler: str | None = None, workers: int = 1, timeout_s: float = 10.0
    ) -> None:
        self.scheduler = scheduler
        self.workers = workers
        self.timeout_s = timeout_s
        self.client: Client | None = None
        self.cluster: LocalCluster | None = None

    def __enter__(self) -> DaskRunner:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise SweepError(
                "prefex sweep runs on Dask: install it with pip install 'prefex[sweep]'"
            ) from None
        logging.getLogger("distributed").setLevel(logging.ERROR)
        if self.scheduler is None:
            self.cluster = local_cluster(LocalCluster, self.workers)
            self.client = Client(self.cluster)
            plural = "es" if self.workers != 1 else ""
            return DaskRunner(
                self.client, f"on a local Dask cluster ({self.workers} process{plural})"
            )
        try:
            self.client = Client(self.scheduler, timeout=self.timeout_s)
        except (OSError, TimeoutError) as exc:
            why = f" ({exc.strerror})" if getattr(exc, "strerror", None) else ""
            raise SweepError(
                f"cannot reach the Dask scheduler at {self.scheduler} within "
                f"{self.timeout_s:g} s{why}: is it running there? (--connect-timeout waits "
                "longer)"
            ) from None
        self._check_workers()
        count = len(self.client.scheduler_info().get("workers", {}))
        return DaskRunner(self.client, f"on the Dask cluster at {self.scheduler} ({count} workers)")

    def _check_workers(self) -> None:
        assert self.client is not None
        try:
            self.client.wait_for_workers(1, timeout=self.timeout_s)
        except (TimeoutError, OSError):
            raise SweepError(
                f"the Dask scheduler at {self.scheduler} has no workers "
                f"(none joined within {self.timeout_s:g} s)"
            ) from None
        try:
            versions: dict[str, Any] = self.client.run(_worker_version)
        except Exception as exc:
            raise SweepError(
                f"the workers of {self.scheduler} cannot run prefex ({type(exc).__name__}: "
                f"{exc}); install prefex {__version__} in their environment"
            ) from None
        others = sorted({str(v) for v in versions.values() if v != __version__})
        if others:
            raise SweepError(
                f"the workers of {self.scheduler} run prefex {', '.join(others)} and this is "
                f"prefex {__version__}: install the same version on the cluster"
            )

    def __exit__(self, *exc: object) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()


#: Dask's default worker environment (distributed.nanny.pre-spawn-environ) that prefex's local
#: workers leave out: MALLOC_TRIM_THRESHOLD_=65536 makes glibc hand freed memory back to the
#: system at every large free, and the learner, which allocates and frees its particle arrays
#: at every update, then runs about 2.3x slower (8 participants of the paper's protocol: 4.74 s
#: against 2.07 s). A sweep's memory is small; its speed is the point.
UNSET_WORKER_ENVIRON = ("MALLOC_TRIM_THRESHOLD_",)


def local_cluster(cluster_class: type[LocalCluster], workers: int) -> LocalCluster:
    """A LocalCluster of ``workers`` single-threaded processes, started without the variables
    of UNSET_WORKER_ENVIRON and leaving this process's environment as it was: Dask's nanny runs
    here and writes its pre-spawn environment into ``os.environ`` (where every process started
    later, a benchmark's baseline included, would inherit it)."""
    import dask

    saved = dict(os.environ)
    unset = {f"distributed.nanny.pre-spawn-environ.{name}": None for name in UNSET_WORKER_ENVIRON}
    try:
        with dask.config.set(unset):
            return cluster_class(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
    finally:
        restore_environ(saved)


def restore_environ(saved: dict[str, str]) -> None:
    """Put ``os.environ`` back to ``saved`` (what was added removed, what changed restored)."""
    for name in set(os.environ) - set(saved):
        del os.environ[name]
    for name, value in saved.items():
        if os.environ.get(name) != value:
            os.environ[name] = value


def _worker_version() -> str:
    from prefex_cli import __version__ as version

    return version
