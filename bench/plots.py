"""The evaluation page's plots, drawn from the result files in bench/results/ and nothing else.

Each plot names the result files it reads (``sources``) and, for every series it draws, the
path of that series in one of those files (``reads``). ``docs/generate.py`` resolves the paths,
draws each plot into ``docs/images/evaluation/NAME.svg`` with the analysis report's figure
style (prefex_cli/report/figure_style.py), and writes what it drew from into
``docs/images/evaluation/plots.json``: for each plot, its sources and each series' source, path
and value. ``--check`` then needs no drawing and no matplotlib of the same version: a plot is
current when its SVG exists and plots.json holds exactly the values its paths give in the
result files now (plot bytes differ between matplotlib versions; the figures do not).

A draw function receives only the resolved values (role -> value), so a plot cannot show a
number that is not in a result file. The SVGs are reproducible on one matplotlib version
(``svg.hashsalt`` fixed, no date in the metadata).

This module imports nothing heavy at import time (bench.results imports it for the page's
embeds); matplotlib and the style are imported when a plot is drawn.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

REPO = Path(__file__).resolve().parents[1]
IMAGES = REPO / "docs" / "images" / "evaluation"
INPUTS = "plots.json"
#: Where the page (docs/evaluation.md) finds the images: relative, for the site and for GitHub.
PAGE_DIRECTORY = "images/evaluation"

Results = dict[str, dict[str, Any]]  # result name (file stem) -> the result file
Path_ = tuple[str, ...]  # keys from the result file's top level down
Reads = dict[str, tuple[str, Path_]]  # role -> (result name, path)
Series = dict[str, Any]  # role -> the value at its path


class PlotInputError(Exception):
    """A plot's path is not in its result file (the file changed shape: update bench/plots.py)."""


@dataclass(frozen=True)
class Plot:
    name: str
    section: str  # the result file whose section of the page embeds the plot
    sources: tuple[str, ...]  # the result files it reads
    alt: str
    caption: str
    reads: Callable[[Results], Reads]
    draw: Callable[[Series], Figure]


# --- what each plot reads -------------------------------------------------------------------

NO_PREFERENCE = "no_preference-report"
CALIBRATION_PRIORS = (
    ("prior_0", "today (no-preference prior 0)"),
    ("prior_0.5", "no_preference: 0.5"),
)


def _reliability_reads(results: Results) -> Reads:
    reads: Reads = {}
    for prior, _ in CALIBRATION_PRIORS:
        base = ("figures", "calibration_linear5", prior)
        for part in ("bins", "recalibration", "hosmer_lemeshow", "participants"):
            reads[f"{prior}.{part}"] = (NO_PREFERENCE, (*base, part))
    return reads


def _guards(results: Results) -> list[str]:
    """The stop guards of bench.studies.no_preference (keys ``auto_walked_guard_G``), in order."""
    row = _at(results, NO_PREFERENCE, ("figures", "linear5", "prior_0.5"))
    prefix = "auto_walked_guard_"
    return [key.removeprefix(prefix) for key in row if key.startswith(prefix)]


def _stopping_reads(results: Results) -> Reads:
    reads: Reads = {}
    for beta in ("beta_inferred", "beta_known"):
        for key in ("comparisons", "top1", "regret", "fixed12_top1", "fixed12_regret"):
            reads[f"learning.{beta}.{key}"] = ("stopping", ("figures", beta, key))
    today = ("figures", "linear5", "prior_0")
    for key in ("top1_12", "regret_12", "auto_walked", "auto_top1", "auto_regret"):
        reads[f"linear.prior_0.{key}"] = (NO_PREFERENCE, (*today, key))
    for guard in _guards(results):
        for key in ("auto_walked", "auto_top1", "auto_regret"):
            path = ("figures", "linear5", "prior_0.5", f"{key}_guard_{guard}")
            reads[f"linear.prior_0.5.{key}_guard_{guard}"] = (NO_PREFERENCE, path)
        path = ("figures", "random", "prior_0.5", f"stopped_by_12_guard_{guard}")
        reads[f"random.prior_0.5.stopped_by_12_guard_{guard}"] = (NO_PREFERENCE, path)
    reads["random.prior_0.stopped_by_12"] = (
        NO_PREFERENCE,
        ("figures", "random", "prior_0", "stopped_by_12"),
    )
    return reads


#: Each participant model under the reward model a lab would use for it (bench.studies.models keys).
CURVES = (
    ("linear_inferred", "linear", "linear people, learning.model: linear"),
    ("ideal_inferred", "ideal", "ideal-point people, learning.model: ideal"),
    ("mixed_inferred", "average", "mixed (half and half), learning.model: average"),
)
#: The same people under the default model, dashed: what keeping the default costs.
DEFAULT_CURVES = (
    ("ideal_inferred", "linear", "ideal-point people, the default linear model"),
    ("mixed_inferred", "linear", "mixed, the default linear model"),
)


def _curve_reads(results: Results) -> Reads:
    reads: Reads = {}
    for condition, model, _ in CURVES + DEFAULT_CURVES:
        for figure in ("top1", "regret"):
            path = ("figures", "results", condition, model, "curve", figure)
            reads[f"{condition}.{model}.{figure}"] = ("models-curve", path)
    reads["participants"] = ("models-curve", ("figures", "participants"))
    reads["seeds"] = ("models-curve", ("figures", "seeds"))
    return reads


def _sweep_reads(results: Results) -> Reads:
    """Each cell's top-1 after every comparison and its answer (bench.studies.sweep_answer),
    in the sweep's order; the cells are those the result file holds."""
    cells = _at(results, "sweep", ("figures", "cells"))
    reads: Reads = {
        "target": ("sweep", ("figures", "target")),
        "participants_per_cell": ("sweep", ("figures", "participants_per_cell")),
    }
    for name in cells:
        for part in ("values", "learner_model", "top1", "target"):
            reads[f"cells.{name}.{part}"] = ("sweep", ("figures", "cells", name, part))
    return reads


# --- drawing --------------------------------------------------------------------------------

COLORS = {"linear": "#1f77b4", "ideal": "#d62728", "mixed": "#2ca02c", "random": "#7f7f7f"}


def _draw_reliability(series: Series) -> Figure:
    from prefex_cli.report.figure_style import Margins, add_source, new_figure

    figure, axes = new_figure(
        7.4, 3.7, 1, 2, Margins(left_in=0.6, right_in=0.5, bottom_in=0.8, top_in=0.55, wspace=0.35)
    )
    for ax, (prior, label) in zip(axes[0], CALIBRATION_PRIORS, strict=True):
        bins = series[f"{prior}.bins"]
        claimed = [b["claimed"] for b in bins]
        observed = [b["observed"] for b in bins]
        below = [b["observed"] - b["observed_low"] for b in bins]
        above = [b["observed_high"] - b["observed"] for b in bins]
        ax.plot([0, 1], [0, 1], ls="--", color="0.6", lw=0.9, label="calibrated")
        ax.errorbar(
            claimed,
            observed,
            yerr=[below, above],
            fmt="none",
            ecolor=COLORS["linear"],
            elinewidth=0.9,
            capsize=2,
        )
        sizes = [8 + 3 * b["participants"] for b in bins]
        ax.scatter(claimed, observed, s=sizes, color=COLORS["linear"], zorder=3, label="a bin")
        for b in bins:
            ax.annotate(
                str(b["participants"]),
                (b["claimed"], b["observed"]),
                textcoords="offset points",
                xytext=(5, -9),
                fontsize=6,
                color="0.35",
            )
        fit = series[f"{prior}.recalibration"]
        test = series[f"{prior}.hosmer_lemeshow"]
        ax.set_title(
            f"{label}\nrecalibration slope {fit['slope']:.2f} ({fit['slope_low']:.2f} to "
            f"{fit['slope_high']:.2f}), Hosmer-Lemeshow p {test['p']:.2g}",
            fontsize=7.5,
        )
        ax.set_xlim(0, 1)
        ax.set_ylim(-0.02, 1.04)
        ax.set_aspect("equal")
        ax.set_xlabel("claimed P(best) of the pick (bin mean)")
    axes[0][0].set_ylabel("how often the pick was the best")
    axes[0][0].legend(loc="upper left")
    people = series["prior_0.participants"]
    figure.text(
        0.5,
        0.075,
        f"linear people, beta inferred, {people} pooled, after 12 comparisons; bars: 95 % "
        "bootstrap interval; label: people in the bin",
        ha="center",
        fontsize=7,
        color="0.3",
    )
    add_source(figure, [f"bench/results/{NO_PREFERENCE}.json"])
    return figure


def _draw_stopping(series: Series) -> Figure:
    from prefex_cli.report.figure_style import Margins, add_source, new_figure

    figure, axes = new_figure(
        8.4, 3.5, 1, 3, Margins(left_in=0.6, right_in=0.3, bottom_in=1.05, wspace=0.4)
    )
    top1, regret, stopped = axes[0]
    fixed = 12  # the paper's session: the comparisons of the keys *_12 and fixed12_*
    for beta, marker in (("beta_inferred", "o"), ("beta_known", "s")):
        walked = series[f"learning.{beta}.comparisons"]
        for ax, key in ((top1, "top1"), (regret, "regret")):
            ax.plot(
                [fixed, walked],
                [series[f"learning.{beta}.fixed12_{key}"], series[f"learning.{beta}.{key}"]],
                marker=marker,
                color="0.55",
                ms=4,
                mfc="white",
                lw=0.9,
                label=f"bench.studies.learning, {beta.replace('_', ' ')}: fixed 12 to auto",
            )
    today = "linear.prior_0."
    auto_walked = series[today + "auto_walked"][0]
    for ax, key in ((top1, "top1"), (regret, "regret")):
        for walked, name, label in (
            (fixed, f"{key}_12", "fixed 12"),
            (auto_walked, f"auto_{key}", "auto"),
        ):
            value = series[today + name]
            ax.errorbar(
                walked,
                value[0],
                yerr=value[1],
                fmt="D",
                ms=4,
                color=COLORS["linear"],
                capsize=2,
                label="bench.studies.no_preference: fixed 12, auto today",
            )
            ax.annotate(
                label,
                (walked, value[0]),
                xytext=(4, 4),
                textcoords="offset points",
                fontsize=6,
                color=COLORS["linear"],
            )
    guarded = "linear.prior_0.5."
    groups = _guard_groups(series)
    for ax, key in ((top1, "auto_top1"), (regret, "auto_regret")):
        points = [
            (
                series[f"{guarded}auto_walked_guard_{guard}"][0],
                series[f"{guarded}{key}_guard_{guard}"],
            )
            for guard in _guard_names(series)
        ]
        ax.errorbar(
            [x for x, _ in points],
            [v[0] for _, v in points],
            yerr=[v[1] for _, v in points],
            fmt="o-",
            ms=4,
            color=COLORS["mixed"],
            capsize=2,
            lw=0.9,
            label="auto, no_preference: 0.5, by stop guard (named right)",
        )
    for (walked, _), (first, label) in groups.items():
        share = series[f"random.prior_0.5.stopped_by_12_guard_{first}"]
        stopped.errorbar(
            walked, share[0], yerr=share[1], fmt="o", ms=4, color=COLORS["mixed"], capsize=2
        )
        stopped.annotate(
            label,
            (walked, share[0]),
            xytext=(-5, 4),
            textcoords="offset points",
            ha="right",
            fontsize=5.5,
            color=COLORS["mixed"],
        )
    share = series["random.prior_0.stopped_by_12"]
    stopped.errorbar(
        auto_walked, share[0], yerr=share[1], fmt="D", ms=4, color=COLORS["linear"], capsize=2
    )
    stopped.annotate(
        "auto today",
        (auto_walked, share[0]),
        xytext=(4, 4),
        textcoords="offset points",
        fontsize=6,
        color=COLORS["linear"],
    )
    stopped.set_ylim(0, None)
    top1.set_ylabel("top-1")
    regret.set_ylabel("mean regret")
    stopped.set_ylabel("share ended by comparison 12")
    for ax in axes[0]:
        ax.set_xlabel("comparisons walked by linear people")
    top1.set_title("linear people: the pick is the best", fontsize=8)
    regret.set_title("linear people: regret of the pick", fontsize=8)
    stopped.set_title("random answerers stopped early", fontsize=8)
    handles, labels = top1.get_legend_handles_labels()
    unique = dict(zip(labels, handles, strict=True))
    figure.legend(
        unique.values(),
        unique.keys(),
        loc="lower center",
        ncol=2,
        bbox_to_anchor=(0.5, 0.045),
        fontsize=6.5,
    )
    add_source(figure, ["bench/results/stopping.json", f"bench/results/{NO_PREFERENCE}.json"])
    return figure


def _guard_groups(series: Series) -> dict[tuple[float, float], tuple[str, str]]:
    """(linear people's comparisons walked, random answerers' share ended by 12) -> (the first
    guard giving them, a label naming every guard that does: guards that stop alike share a
    point)."""
    alike: dict[tuple[float, float], list[str]] = {}
    for guard in _guard_names(series):
        walked = series[f"linear.prior_0.5.auto_walked_guard_{guard}"][0]
        share = series[f"random.prior_0.5.stopped_by_12_guard_{guard}"][0]
        alike.setdefault((walked, share), []).append(guard)
    return {point: (guards[0], _guard_label(guards)) for point, guards in alike.items()}


def _guard_names(series: Series) -> list[str]:
    prefix = "linear.prior_0.5.auto_walked_guard_"
    return [key.removeprefix(prefix) for key in series if key.startswith(prefix)]


def _guard_label(guards: list[str]) -> str:
    names = [guard for guard in guards if float(guard) <= 1]
    text = "guard " + ", ".join(names) if names else ""
    if len(names) < len(guards):  # a guard above 1 never holds: no guard
        text = f"{text} or none" if names else "no guard"
    return text


def _draw_curves(series: Series) -> Figure:
    from prefex_cli.report.figure_style import Margins, add_source, new_figure

    figure, axes = new_figure(
        7.0, 3.4, 1, 2, Margins(left_in=0.6, bottom_in=1.05, top_in=0.4, wspace=0.28)
    )
    colors = (COLORS["linear"], COLORS["ideal"], COLORS["mixed"])
    for ax, figure_name in zip(axes[0], ("top1", "regret"), strict=True):
        for (condition, model, label), color in zip(CURVES, colors, strict=True):
            points = series[f"{condition}.{model}.{figure_name}"]
            x = list(range(1, len(points) + 1))
            mean = [p[0] for p in points]
            low = [p[0] - (p[1] or 0.0) for p in points]
            high = [p[0] + (p[1] or 0.0) for p in points]
            ax.fill_between(x, low, high, color=color, alpha=0.18, lw=0)
            ax.plot(x, mean, color=color, label=label)
        for (condition, model, label), color in zip(DEFAULT_CURVES, colors[1:], strict=True):
            points = series[f"{condition}.{model}.{figure_name}"]
            x = list(range(1, len(points) + 1))
            ax.plot(x, [p[0] for p in points], color=color, ls="--", lw=0.9, label=label)
        ax.axvline(12, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel("comparisons")
        ax.set_xlim(1, len(points))
    axes[0][0].text(12.3, 0.02, "the paper's session", fontsize=6, color="0.4")
    axes[0][0].set_ylabel("top-1: the pick is the best")
    axes[0][1].set_ylabel("mean regret")
    axes[0][0].set_ylim(0, None)
    axes[0][1].set_ylim(0, None)
    seeds = ", ".join(str(seed) for seed in series["seeds"])
    figure.legend(
        *axes[0][0].get_legend_handles_labels(),
        loc="lower center",
        ncol=2,
        bbox_to_anchor=(0.5, 0.055),
        fontsize=6.5,
    )
    figure.text(
        0.5,
        0.965,
        f"beta inferred; {series['participants']} people on each of seeds {seeds}; "
        "band: mean +- standard error across seeds",
        ha="center",
        va="top",
        fontsize=7,
        color="0.3",
    )
    add_source(figure, ["bench/results/models-curve.json"])
    return figure


def _sweep_cells(series: Series) -> list[str]:
    prefix, suffix = "cells.", ".top1"
    names = [k for k in series if k.startswith(prefix) and k.endswith(suffix)]
    return [k[len(prefix) : -len(suffix)] for k in names]


SWEEP_MODELS = {"linear": "linear", "ideal": "ideal-point", "mixed": "mixed"}
SWEEP_METRICS = {"top1": "top-1", "regret": "mean regret", "alignment": "median alignment"}


def _draw_sweep(series: Series) -> Figure:
    from prefex_cli.report.figure_style import Margins, add_source, new_figure

    figure, axes = new_figure(
        7.4,
        3.7,
        1,
        2,
        Margins(left_in=0.6, right_in=0.2, bottom_in=1.05, top_in=0.62, wspace=0.45),
        gridspec_kw={"width_ratios": [1.6, 1]},
    )
    curves, answers = axes[0]
    target = series["target"]
    goal = target["value"]
    metric = SWEEP_METRICS.get(target["metric"], target["metric"])
    cells = _sweep_cells(series)
    labels = []
    longest = 1
    for row, name in enumerate(cells):
        values = list(series[f"cells.{name}.values"].values())
        model = str(values[0])
        rule = ", ".join(str(value) for value in values[1:])
        color = COLORS.get(model, "0.3")
        dashed = rule != "none" and rule != ""
        label = f"{SWEEP_MODELS.get(model, model)}, stop: {rule}" if rule else model
        labels.append(label)
        points = series[f"cells.{name}.top1"]
        x = list(range(1, len(points) + 1))
        longest = max(longest, len(points))
        mean = [p["value"] for p in points]
        se = [p["se"] or 0.0 for p in points]
        curves.fill_between(
            x,
            [m - s for m, s in zip(mean, se, strict=True)],
            [m + s for m, s in zip(mean, se, strict=True)],
            color=color,
            alpha=0.10 if dashed else 0.18,
            lw=0,
        )
        curves.plot(x, mean, color=color, ls="--" if dashed else "-", lw=1.1, label=label)
        reach = series[f"cells.{name}.target"]
        within = reach["within"]
        if reach["comparisons"] is None:
            answers.annotate(
                f"not within {within}",
                (0.5, row),
                xytext=(2, 0),
                textcoords="offset points",
                va="center",
                fontsize=6,
                color=color,
            )
            continue
        low, high = reach["ci95"]
        top = high if high is not None else within
        answers.plot([low, top], [row, row], color=color, lw=1.4, ls="--" if dashed else "-")
        answers.plot(reach["comparisons"], row, "o", color=color, ms=4)
        if high is None:
            answers.plot(within, row, ">", color=color, ms=4)
    curves.axhline(goal, color="0.5", lw=0.8, ls=":")
    curves.text(1.2, goal + 0.015, f"target: {metric} {goal}", fontsize=6, color="0.4")
    curves.set_xlim(1, longest)
    curves.set_ylim(0, 1)
    curves.set_xlabel("comparisons in the session")
    curves.set_ylabel("top-1: the pick is the best")
    answers.set_yticks(range(len(cells)))
    answers.set_yticklabels(labels, fontsize=6)
    answers.set_ylim(len(cells) - 0.5, -0.5)
    answers.set_xlim(0, longest + 1)
    answers.set_xlabel(f"comparisons to reach {metric} {goal}")
    answers.set_title(
        "where the mean reaches it (dot),\n95 % interval (line; >: past the walk)", fontsize=7
    )
    figure.legend(
        *curves.get_legend_handles_labels(),
        loc="lower center",
        ncol=3,
        bbox_to_anchor=(0.5, 0.055),
        fontsize=6.5,
    )
    learners = sorted({str(series[f"cells.{name}.learner_model"]) for name in cells})
    figure.text(
        0.5,
        0.965,
        f"{series['participants_per_cell']} simulated participants a cell, the learner's "
        f"reward model: {', '.join(learners)}; band: mean +- standard error",
        ha="center",
        va="top",
        fontsize=7,
        color="0.3",
    )
    add_source(figure, ["bench/results/sweep.json"])
    return figure


PLOTS = (
    Plot(
        "reliability",
        NO_PREFERENCE,
        (NO_PREFERENCE,),
        "Reliability diagrams: claimed P(best) against how often the pick was right",
        "Reliability after 12 comparisons: each bin's mean claimed P(best) against how often "
        "the pick was the best, with 95 % bootstrap intervals, today and with the no-preference "
        "component on.",
        _reliability_reads,
        _draw_reliability,
    ),
    Plot(
        "models-curve",
        "models-curve",
        ("models-curve",),
        "Top-1 and regret after each comparison, per participant model",
        "Top-1 and mean regret after each comparison, each kind of participant under the "
        "reward model a lab would use for it (mean and standard error across seeds), and dashed "
        "the same people under the default linear model.",
        _curve_reads,
        _draw_curves,
    ),
    Plot(
        "stopping",
        "stopping",
        ("stopping", NO_PREFERENCE),
        "The stopping trade-off: comparisons walked against top-1, regret and early stops",
        "The stopping trade-off: comparisons walked against top-1 and regret for linear "
        "people, and the share of random answerers a rule ends by comparison 12, for fixed "
        "12, `stop: auto` and its no-preference guards.",
        _stopping_reads,
        _draw_stopping,
    ),
    Plot(
        "sweep",
        "sweep",
        ("sweep",),
        "The example sweep's answer: top-1 against the comparisons in a session",
        "The example sweep's answer: top-1 after each comparison for each kind of participant, "
        "walking every comparison (solid) or with `stop: auto` (dashed; a session that "
        "stopped keeps its pick at the stop), with its standard error as a band, and where "
        "each cell's mean top-1 reaches the target, with its 95 % interval.",
        _sweep_reads,
        _draw_sweep,
    ),
)


# --- resolving, writing and checking --------------------------------------------------------


def _at(results: Results, source: str, path: Path_) -> Any:
    if source not in results:
        raise PlotInputError(f"bench/results/{source}.json is missing: a plot reads it")
    value: Any = results[source]
    for depth, key in enumerate(path):
        if not isinstance(value, dict) or key not in value:
            where = ".".join(path[: depth + 1])
            raise PlotInputError(
                f"bench/results/{source}.json has no {where}: bench/plots.py reads it"
            )
        value = value[key]
    return value


def inputs(plot: Plot, results: Results) -> dict[str, Any]:
    """What ``plot`` draws from: its file, sources and each series' source, path and value."""
    series = {}
    for role, (source, path) in plot.reads(results).items():
        if source not in plot.sources:
            raise PlotInputError(f"plot {plot.name} reads {source}, not among its sources")
        series[role] = {"source": source, "path": list(path), "value": _at(results, source, path)}
    return {
        "file": f"{plot.name}.svg",
        "sources": [f"bench/results/{source}.json" for source in plot.sources],
        "series": series,
    }


def all_inputs(results: Results) -> dict[str, Any]:
    return {
        "generated": "by docs/generate.py from bench/results/*.json (bench/plots.py): never edit",
        "plots": {plot.name: inputs(plot, results) for plot in PLOTS},
    }


def draw(plot: Plot, results: Results) -> Figure:
    """The plot's figure, in the report's style, from its resolved series only."""
    from prefex_cli.report.figure_style import styled

    values = {role: read["value"] for role, read in inputs(plot, results)["series"].items()}
    with styled():
        return plot.draw(values)


def write_plots(results: Results, directory: Path = IMAGES) -> list[Path]:
    """Draw every plot into ``directory`` as NAME.svg, and write plots.json beside them."""
    from prefex_cli.report.figure_style import styled

    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for plot in PLOTS:
        figure = draw(plot, results)
        path = directory / f"{plot.name}.svg"
        with styled():  # svg.hashsalt is read when saving
            figure.savefig(path, format="svg", metadata={"Date": None})
        written.append(path)
    (directory / INPUTS).write_text(json.dumps(all_inputs(results), indent=1) + "\n")
    return written


def stale_plots(results: Results, directory: Path = IMAGES) -> list[str]:
    """Why each plot is not current, one line each: its SVG is missing, or plots.json does not
    hold what its result files give now (a result changed and the plots were not redrawn)."""
    where = directory.relative_to(REPO) if directory.is_relative_to(REPO) else directory
    recorded_path = directory / INPUTS
    if not recorded_path.exists():
        return [f"{where}/{INPUTS} is missing: run python docs/generate.py"]
    recorded = json.loads(recorded_path.read_text()).get("plots", {})
    stale = []
    for plot in PLOTS:
        if not (directory / f"{plot.name}.svg").exists():
            stale.append(f"{where}/{plot.name}.svg is missing: run python docs/generate.py")
        elif recorded.get(plot.name) != inputs(plot, results):
            sources = ", ".join(f"bench/results/{source}.json" for source in plot.sources)
            stale.append(
                f"{where}/{plot.name}.svg was drawn from other figures than {sources} hold "
                "now: run python docs/generate.py"
            )
    for name in sorted(set(recorded) - {plot.name for plot in PLOTS}):
        stale.append(
            f"{where}/{INPUTS} lists {name}, which is no plot: run python docs/generate.py"
        )
    return stale


def embeds(section: str) -> list[str]:
    """The page's lines embedding the plots of ``section``'s result file, with captions."""
    lines = []
    for plot in PLOTS:
        if plot.section != section:
            continue
        sources = " and ".join(f"`bench/results/{source}.json`" for source in plot.sources)
        lines += [
            f"![{plot.alt}]({PAGE_DIRECTORY}/{plot.name}.svg)",
            "",
            f"*{plot.caption} Drawn from {sources} by docs/generate.py.*",
            "",
        ]
    return lines
