"""``prefex simulate``: many simulated participants, per-comparison learning metrics."""

from __future__ import annotations

from pathlib import Path

import orjson
import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ..errors import UsageError
from ..learning.models import LEARNING_MODELS
from ..learning.stopping import parse_stop
from ..records.features import FEATURE_NAMES
from ..simulate import PREFERENCES, SimulationConfig, SimulationReport, simulate
from .common import (
    as_command,
    compact_table,
    console,
    err_console,
    parse_floats,
    protocol_option,
)


def register(app: typer.Typer) -> None:
    app.command("simulate")(simulate_command)


def simulate_command(
    protocol: Path | None = typer.Option(
        None,
        "--protocol",
        "-p",
        help="Protocol file.  [default: the paper's, protocols/ramella2024.yaml]",
    ),
    participants: int = typer.Option(
        200, "--participants", "-n", min=1, metavar="<int>", help="Simulated participants."
    ),
    seed: int = typer.Option(
        0,
        "--seed",
        min=0,
        metavar="<int>",
        help="Seed of the whole study: batches, hidden weights, answers and learners.",
    ),
    beta: float = typer.Option(5.0, "--beta", help="The participants' true rationality."),
    model_beta: float | None = typer.Option(
        None,
        "--model-beta",
        help="The learner's beta, fixed at this value.  [default: what the protocol's "
        "learning.beta says, as a session does: infer in the paper's protocol]",
    ),
    infer_beta: bool = typer.Option(
        False,
        "--infer-beta",
        help="The learner infers beta (log-uniform prior over the protocol's beta_prior), "
        "whatever the protocol says.",
    ),
    known_beta: bool = typer.Option(
        False,
        "--known-beta",
        help="The learner is told the participants' true --beta (no session knows it; the "
        "best a learner can do).",
    ),
    acquisition: str | None = typer.Option(
        None,
        "--acquisition",
        "-a",
        help="How pairs are "
        "chosen: an acquisition, auto, or a schedule such "
        "as 'expected_alignment:6, "
        "best_profile_information'.  [default: the "
        "protocol's; in aprel mode mutual_information]",
    ),
    comparisons: int | None = typer.Option(
        None,
        "--comparisons",
        min=1,
        metavar="<int>",
        help="Comparisons per participant.  [default: the protocol's]",
    ),
    mode: str | None = typer.Option(
        None, "--mode", help="prefex or aprel (APReL's exact settings).  [default: the protocol's]"
    ),
    weights: str | None = typer.Option(
        None,
        "--weights",
        help="Fix every participant's "
        "hidden weights: six comma-separated numbers, in the "
        "order " + ", ".join(FEATURE_NAMES) + ".",
    ),
    preference: str = typer.Option(
        "linear",
        "--preference",
        help="Who the participants are: "
        + ", ".join(PREFERENCES)
        + " (hidden weights; an ideal profile and importances; a mix of the two).",
    ),
    ideal_share: float = typer.Option(
        0.5, "--ideal-share", help="With --preference mixed: the share of ideal-point people."
    ),
    model: str | None = typer.Option(
        None,
        "--model",
        help="The learner's reward model: " + ", ".join(LEARNING_MODELS) + ".  [default: the "
        "protocol's]",
    ),
    stop: str | None = typer.Option(
        None,
        "--stop",
        help="Stopping rule: none, auto, or key=value pairs such as "
        "'expected_regret=0.05,min_comparisons=6,max_comparisons=20'.  [default: the protocol's]",
    ),
    equal_delta: float = typer.Option(
        0.0, "--equal-delta", help="The participants' weak-comparison delta (0: never equal)."
    ),
    equal_threshold: float = typer.Option(
        0.0,
        "--equal-threshold",
        help="The participants answer 'about equal' when the utilities differ by less.",
    ),
    position_bias: float = typer.Option(
        0.0, "--position-bias", help="Utility the participants add to the second profile."
    ),
    jobs: int = typer.Option(
        1, "--jobs", "-j", min=0, metavar="<int>", help="Worker processes (0: one per core)."
    ),
    json_out: Path | None = typer.Option(None, "--json", help="Write the metrics here as JSON."),
) -> None:
    """Simulate many learners and participants: alignment, top-1, regret, timing.

    Simulated participants (linear, ideal-point or mixed preferences) answer the learner's
    queries; the table and the JSON give the figures after each comparison, the JSON also
    each participant's P(best) of the preferred profile and whether it was the true best.
    """

    with as_command():
        if sum((model_beta is not None, infer_beta, known_beta)) > 1:
            raise UsageError(
                "--model-beta, --infer-beta and --known-beta exclude each other; give one"
            )
        spec = protocol_option(protocol)
        if model_beta is not None:
            learner_beta: float | None = model_beta
        elif known_beta:
            learner_beta = beta
        elif infer_beta:
            learner_beta = None
        else:  # what a session on this protocol does
            learner_beta = spec.learning.beta
        config = SimulationConfig(
            protocol=spec,
            participants=participants,
            seed=seed,
            beta=beta,
            model_beta=learner_beta,
            acquisition=acquisition,
            comparisons=comparisons,
            mode=spec.learning.mode if mode is None else mode,
            weights=None
            if weights is None
            else parse_floats(weights, len(FEATURE_NAMES), "--weights"),
            jobs=jobs,
            preference=preference,
            ideal_share=ideal_share,
            equal_delta=equal_delta,
            equal_threshold=equal_threshold,
            position_bias=position_bias,
            model=model,
            stop=None if stop is None else parse_stop(stop),
        )
        if model_beta is None and not (infer_beta or known_beta):
            how = "infers beta" if learner_beta is None else f"fixes beta at {learner_beta:g}"
            err_console.print(
                f"The learner {how}, as the protocol's learning.beta says and a session does "
                "(--known-beta: the learner is told the true --beta).",
                markup=False,
            )
        report = _run_with_progress(config)
        console.print(_table(report))
        if json_out is not None:
            json_out.write_bytes(orjson.dumps(report.to_json(), option=orjson.OPT_INDENT_2) + b"\n")
            console.print(f"Wrote {json_out}", markup=False)


def _run_with_progress(config: SimulationConfig) -> SimulationReport:
    columns = (
        TextColumn("simulating"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("participants"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=err_console, transient=True) as progress:
        task = progress.add_task("simulate", total=config.participants)
        return simulate(config, lambda done, total: progress.update(task, completed=done))


def _table(report: SimulationReport) -> Table:
    settings = report.config.to_dict()
    title = (
        f"{settings['participants']} {settings['preference']} participants, beta "
        f"{settings['beta']:g}, model beta {settings['model_beta']}, {settings['mode']} mode, "
        f"{settings['model']} model, {settings['acquisition']}, batch of "
        f"{settings['batch_size']}, seed {settings['seed']}"
    )
    stopping = report.config.stop_rule.enabled
    # headers of at most 6 characters a line: 11 columns fit 80 characters
    columns = ["k", "align\nmedian", "align\nmean", "top-1", "P\n(best)", "regret", "misfit"]
    columns += ["still\nwalks"] if stopping else []
    columns += ["repeat\npairs", "update\nms", "query\nms"]
    caption = (
        "after comparison k: median and mean cos(E[w], w*) (linear participants), share of "
        "learners on the true best profile, mean P(best) they claim for it, mean normalized "
        "regret, share flagged by the fit check, "
        + ("share still walking, " if stopping else "")
        + "share of repeated pairs, median learner time"
        + (
            f"; {report.comparisons_walked_mean:.2f} comparisons walked on average"
            if stopping
            else ""
        )
    )
    # compact: 11 columns of figures fit 80 characters, so no figure is cut
    table = compact_table(title, escape(caption))
    for column in columns:
        table.add_column(column, justify="right")
    for metrics in report.per_comparison:
        cells = [
            str(metrics.comparison),
            _figure(metrics.alignment_median),
            _figure(metrics.alignment_mean),
            f"{metrics.top1_rate:.3f}",
            f"{metrics.p_best_preferred_mean:.3f}",
            f"{metrics.regret_mean:.3f}",
            f"{metrics.misfit_rate:.3f}",
        ]
        cells += [f"{metrics.walking_rate:.3f}"] if stopping else []
        cells += [
            f"{metrics.repeat_rate:.3f}",
            f"{metrics.update_ms_median:.1f}",
            f"{metrics.query_ms_median:.1f}",
        ]
        table.add_row(*cells)
    return table


def _figure(value: float) -> str:
    return "-" if value != value else f"{value:.3f}"  # NaN: no linear participant
