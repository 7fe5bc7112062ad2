"""What a sweep found, per cell: the learning figures after each comparison with their standard
errors, the comparisons walked, and the smallest number of comparisons that reaches the target.

After comparison k (1-based), over the cell's N participants (a participant stopped by a
stopping rule keeps the values at its stop):

- top-1: share whose preferred profile is the true best; SE sqrt(p (1 - p) / N);
- regret: mean normalized regret (0 best .. 1 worst profile of the batch); SE sd / sqrt(N);
- median alignment of the learned and true weights (linear participants only; NaN without
  any); SE from the bootstrap below;
- calibration: the learner's mean P(best) of its preferred profile, its gap to the observed
  top-1 (positive: overconfident; SE of the paired difference) and the Brier score;
- walking: share not yet stopped before comparison k.

The smallest k reaching the target is read off the mean curve; its 95 % interval comes from
resampling the participants (``BOOTSTRAP`` times, seeded by the sweep's seed and the cell: the
figures do not change from run to run). "Not reached" when the curve never reaches it within
the comparisons walked; the interval's upper end is None when more than 2.5 % of the
resamples never reach it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import __version__
from .rows import ChunkRows
from .sweep_file import Cell, SweepSpec, Target

BOOTSTRAP = 500


@dataclass(frozen=True)
class Estimate:
    value: float
    se: float

    def to_dict(self) -> dict[str, float | None]:
        return {"value": _number(self.value), "se": _number(self.se)}


@dataclass(frozen=True)
class TargetReach:
    """The smallest comparisons count reaching the target (None: not within ``limit``), its
    95 % interval (high None: beyond the comparisons walked) and the share of resamples that
    reach it at all."""

    comparisons: int | None
    low: int | None
    high: int | None
    reached_share: float
    limit: int

    def describe(self) -> str:
        """``7 [6, 9]``, ``7 [5, >12]`` (the interval's top beyond the comparisons walked) or
        ``not reached in 12``."""
        if self.comparisons is None:
            return f"not reached in {self.limit}"
        high = f"{self.high}" if self.high is not None else f">{self.limit}"
        return f"{self.comparisons} [{self.low}, {high}]"

    def to_dict(self) -> dict[str, Any]:
        return {
            "comparisons": self.comparisons,
            "ci95": [self.low, self.high],
            "reached_share": round(self.reached_share, 4),
            "within": self.limit,
        }


@dataclass(frozen=True)
class CellSummary:
    cell: Cell
    participants: int
    ideal_share: float  # share of ideal-point participants
    walked: Estimate
    top1: tuple[Estimate, ...]  # one per comparison k = 1..K
    regret: tuple[Estimate, ...]
    alignment: tuple[Estimate, ...]  # median, NaN without linear participants
    p_best: tuple[float, ...]
    calibration_gap: tuple[Estimate, ...]
    brier: tuple[Estimate, ...]
    misfit: tuple[float, ...]
    walking: tuple[float, ...]
    reach: TargetReach

    @property
    def comparisons(self) -> int:
        return len(self.top1)

    def to_dict(self) -> dict[str, Any]:
        per_comparison = []
        for k in range(self.comparisons):
            per_comparison.append(
                {
                    "comparison": k + 1,
                    "top1": self.top1[k].to_dict(),
                    "regret": self.regret[k].to_dict(),
                    "alignment_median": self.alignment[k].to_dict(),
                    "p_best_mean": _number(self.p_best[k]),
                    "calibration_gap": self.calibration_gap[k].to_dict(),
                    "brier": self.brier[k].to_dict(),
                    "misfit_rate": _number(self.misfit[k]),
                    "walking": _number(self.walking[k]),
                }
            )
        return {
            "index": self.cell.index,
            "key": self.cell.key,
            "label": self.cell.label,
            "values": dict(self.cell.values),
            "participants": self.participants,
            "ideal_share": _number(self.ideal_share),
            "comparisons_walked": self.walked.to_dict(),
            "target": self.reach.to_dict(),
            "final": per_comparison[-1] if per_comparison else None,
            "per_comparison": per_comparison,
        }


def summarize_cell(spec: SweepSpec, cell: Cell, rows: ChunkRows) -> CellSummary:
    count = len(rows)
    top1 = rows.traces["top1"].astype(np.float64)
    regret = rows.traces["regret"].astype(np.float64)
    alignment = rows.traces["alignment"].astype(np.float64)
    p_best = rows.traces["p_best_preferred"].astype(np.float64)
    k_count = top1.shape[1]
    steps = np.arange(1, k_count + 1)
    walking = (rows.stopped_at[:, None] >= steps[None, :]).mean(axis=0)
    linear = ~np.isnan(alignment[:, 0]) if k_count else np.zeros(count, bool)
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(cell.index, 7)))
    draws = rng.integers(0, count, size=(BOOTSTRAP, count))
    alignment_boot = _bootstrap_medians(alignment[linear], draws, linear)
    alignment_median = _median(alignment[linear])
    gap = p_best - top1
    brier = gap**2
    reach = _reach(spec.target, top1, regret, alignment_median, alignment_boot, draws)
    walked = rows.stopped_at.astype(float)
    return CellSummary(
        cell=cell,
        participants=count,
        ideal_share=float(np.mean([p == "ideal" for p in rows.preference])) if count else 0.0,
        walked=Estimate(float(walked.mean()), _se(walked)),
        top1=tuple(Estimate(p, math.sqrt(p * (1 - p) / count)) for p in top1.mean(axis=0)),
        regret=_estimates(regret),
        alignment=tuple(
            Estimate(float(m), float(np.nanstd(b, ddof=1)) if linear.sum() > 1 else math.nan)
            for m, b in zip(alignment_median, alignment_boot.T, strict=True)
        ),
        p_best=tuple(float(v) for v in p_best.mean(axis=0)),
        calibration_gap=_estimates(gap),
        brier=_estimates(brier),
        misfit=tuple(float(v) for v in rows.traces["misfit"].mean(axis=0)),
        walking=tuple(float(v) for v in walking),
        reach=reach,
    )


def summarize(spec: SweepSpec, rows: list[ChunkRows]) -> list[CellSummary]:
    return [summarize_cell(spec, cell, r) for cell, r in zip(spec.cells, rows, strict=True)]


def summary_document(spec: SweepSpec, cells: list[CellSummary]) -> dict[str, Any]:
    """summary.json."""
    return {
        "sweep": spec.name,
        "description": spec.description,
        "source": spec.source,
        "protocol": spec.protocol_path,
        "prefex": __version__,
        "participants_per_cell": spec.participants,
        "seed": spec.seed,
        "target": {
            "metric": spec.target.metric,
            "value": spec.target.value,
            "text": spec.target.describe(),
        },
        "axes": {name: list(values) for name, values in spec.axes},
        "set": dict(spec.fixed),
        "data_source": "simulated participants (prefex sweep)",
        "cells": [cell.to_dict() for cell in cells],
    }


def _estimates(values: NDArray[np.float64]) -> tuple[Estimate, ...]:
    means = values.mean(axis=0)
    count = values.shape[0]
    sds = values.std(axis=0, ddof=1) if count > 1 else np.full(values.shape[1], np.nan)
    return tuple(
        Estimate(float(m), float(s) / math.sqrt(count)) for m, s in zip(means, sds, strict=True)
    )


def _se(values: NDArray[np.float64]) -> float:
    if len(values) < 2:
        return math.nan
    return float(values.std(ddof=1) / math.sqrt(len(values)))


def _median(values: NDArray[np.float64]) -> NDArray[np.float64]:
    if values.shape[0] == 0:
        return np.full(values.shape[1], np.nan)
    return np.median(values, axis=0)


def _bootstrap_medians(
    values: NDArray[np.float64], draws: NDArray[np.int64], linear: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """(BOOTSTRAP, K) medians over the linear participants of each resample of all
    participants (a resample's linear participants are those it drew)."""
    k_count = values.shape[1]
    if values.shape[0] == 0:
        return np.full((draws.shape[0], k_count), np.nan)
    position = np.cumsum(linear) - 1  # row of each linear participant in ``values``
    medians = np.empty((draws.shape[0], k_count))
    for b, draw in enumerate(draws):
        picked = draw[linear[draw]]
        medians[b] = np.median(values[position[picked]], axis=0) if len(picked) else np.nan
    return medians


def _reach(
    target: Target,
    top1: NDArray[np.float64],
    regret: NDArray[np.float64],
    alignment_median: NDArray[np.float64],
    alignment_boot: NDArray[np.float64],
    draws: NDArray[np.int64],
) -> TargetReach:
    limit = top1.shape[1]
    if target.metric == "alignment":
        curve, boot = alignment_median, alignment_boot
    else:
        values = top1 if target.metric == "top1" else regret
        curve = values.mean(axis=0)
        boot = values[draws].mean(axis=1)  # (BOOTSTRAP, K)
    first = _first_reached(target, curve[None, :])[0]
    resampled = _first_reached(target, boot)
    reached = resampled[resampled > 0]
    share = len(reached) / len(resampled)
    if first == 0:
        return TargetReach(None, None, None, share, limit)
    ordered = np.sort(np.where(resampled > 0, resampled, limit + 1))
    low = int(ordered[math.floor(0.025 * (len(ordered) - 1))])
    high_value = int(ordered[math.ceil(0.975 * (len(ordered) - 1))])
    high = high_value if high_value <= limit else None
    return TargetReach(int(first), min(low, int(first)), high, share, limit)


def _first_reached(target: Target, curves: NDArray[np.float64]) -> NDArray[np.int64]:
    """The first k (1-based) each curve reaches the target at, 0 if never."""
    with np.errstate(invalid="ignore"):
        hit = curves <= target.value if target.lower_is_better else curves >= target.value
    hit &= ~np.isnan(curves)
    first = hit.argmax(axis=1) + 1
    return np.where(hit.any(axis=1), first, 0)


def _number(value: float) -> float | None:
    return None if math.isnan(value) else round(float(value), 6)
