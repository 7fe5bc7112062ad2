"""The documentation tells the truth: generated pages are what the code gives, every figure on
the evaluation page is in a committed result file, no page points outside the repository, and
the examples in the pages do what their text says."""

from __future__ import annotations

import copy
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from bench.plots import IMAGES, PLOTS, PlotInputError, inputs, stale_plots, write_plots
from bench.results import load_results, numbers_in
from prefex_cli.learning.schedule import FIXED_BETA_SCHEDULE, AcquisitionSchedule
from prefex_cli.protocol import load_protocol
from prefex_cli.protocol.ranges import FEATURE_BOUNDS, RANGES, STUDY_DAY_H

REPO = Path(__file__).resolve().parents[1]
DOCS = REPO / "docs"


def page(name: str) -> str:
    return (DOCS / name).read_text(encoding="utf-8")


def test_the_generated_pages_are_what_the_code_gives() -> None:
    done = subprocess.run(
        [sys.executable, str(DOCS / "generate.py"), "--check"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_key_reference_lists_every_range() -> None:
    reference = page("reference/protocol-keys.md")
    for key, bound in RANGES.items():
        assert f"| `{key}` |" in reference and f"| {bound} |" in reference, key
    for kind, bound in FEATURE_BOUNDS.items():
        assert f"_{kind}` |" in reference and f"| {bound} |" in reference, kind
    assert f"at most {STUDY_DAY_H:g} h" in page("protocol-files.md")


def test_every_figure_on_the_evaluation_page_is_in_a_result_file() -> None:
    known = {n.lstrip("-") for _, result in load_results() for n in numbers_in(result)}
    text = page("evaluation.md")
    shown = re.findall(r"(?<![\w.])\d+(?:[.,]\d+)*(?![\w])", text)
    missing = sorted({number for number in shown if number not in known})
    assert missing == []


def _figure(results: dict[str, Any], source: str, *path: str) -> Any:
    value = results[source]
    for key in path:
        value = value[key]
    return value


def test_every_plot_on_the_evaluation_page_exists_and_names_its_result_files() -> None:
    text = page("evaluation.md")
    embedded = re.findall(r"!\[[^\]]*\]\((images/evaluation/[^)]+)\)", text)
    assert sorted(embedded) == sorted(f"images/evaluation/{plot.name}.svg" for plot in PLOTS)
    for plot in PLOTS:
        assert (IMAGES / f"{plot.name}.svg").is_file(), plot.name
        (caption,) = re.findall(rf"{plot.name}\.svg\)\n\n\*(.*)\*\n", text)
        for source in plot.sources:
            assert f"`bench/results/{source}.json`" in caption, plot.name


def test_every_plot_series_is_the_figure_at_its_path_in_its_result_file() -> None:
    """plots.json, written with the SVGs, against the result files read here directly."""
    drawn = json.loads((IMAGES / "plots.json").read_text())["plots"]
    assert sorted(drawn) == sorted(plot.name for plot in PLOTS)
    files = {
        path.stem: json.loads(path.read_text()) for path in (REPO / "bench/results").glob("*.json")
    }
    for plot in PLOTS:
        assert drawn[plot.name]["sources"] == [f"bench/results/{s}.json" for s in plot.sources]
        assert drawn[plot.name]["series"], plot.name
        for role, series in drawn[plot.name]["series"].items():
            assert series["source"] in plot.sources, (plot.name, role)
            value = _figure(files, series["source"], *series["path"])
            assert series["value"] == value, (plot.name, role)


def _perturbed(results: dict[str, Any], source: str, *path: str) -> dict[str, Any]:
    changed = copy.deepcopy(results)
    *parents, last = path
    holder = _figure(changed, source, *parents)
    value = holder[last]
    holder[last] = [value[0] + 0.001, *value[1:]] if isinstance(value, list) else value + 0.001
    return changed


@pytest.mark.parametrize(
    ("source", "path", "stale"),
    [
        (
            "no_preference-report",
            ("calibration_linear5", "prior_0.5", "participants"),
            "reliability",
        ),
        ("no_preference-report", ("linear5", "prior_0", "auto_top1"), "stopping"),
        ("stopping", ("beta_known", "top1"), "stopping"),
        ("sweep", ("cells", "linear, none", "target", "comparisons"), "sweep"),
        ("damage", ("flips",), None),
    ],
)
def test_a_changed_result_figure_leaves_the_plots_drawn_from_it_stale(
    source: str, path: tuple[str, ...], stale: str | None
) -> None:
    results = dict(load_results())
    assert stale_plots(results) == []
    found = stale_plots(_perturbed(results, source, "figures", *path))
    if stale is None:
        assert found == []
        return
    sources = ", ".join(
        f"bench/results/{s}.json" for s in next(p for p in PLOTS if p.name == stale).sources
    )
    assert found == [
        f"docs/images/evaluation/{stale}.svg was drawn from other figures than {sources} hold "
        "now: run python docs/generate.py"
    ]


def test_a_changed_point_of_the_curve_leaves_its_plot_stale() -> None:
    results = dict(load_results())
    curve = ("figures", "results", "ideal_inferred", "ideal", "curve", "top1")
    changed = copy.deepcopy(results)
    _figure(changed, "models-curve", *curve)[11][0] += 0.001
    assert [line.split(" ")[0] for line in stale_plots(changed)] == [
        "docs/images/evaluation/models-curve.svg"
    ]


def test_a_result_file_without_a_plotted_figure_is_one_line_naming_it() -> None:
    results = copy.deepcopy(dict(load_results()))
    del results["sweep"]["figures"]["cells"]["linear, none"]["top1"]
    plot = next(plot for plot in PLOTS if plot.name == "sweep")
    with pytest.raises(PlotInputError) as error:
        inputs(plot, results)
    assert str(error.value) == (
        "bench/results/sweep.json has no figures.cells.linear, none.top1: bench/plots.py reads it"
    )


def test_the_sweeps_table_and_finding_are_its_figures() -> None:
    """The example sweep's section: the table is the one bench.studies.sweep_answer builds from
    the recorded figures, and every number of the finding is one of those figures."""
    from bench.studies.sweep_answer import table

    result = dict(load_results())["sweep"]
    assert result["table"] == table(result["figures"])
    figures = set(numbers_in(result["figures"]))
    typed = re.findall(r"(?<![\w.])\d+(?:[.,]\d+)*(?![\w])", result["finding"])
    assert typed and sorted(set(typed) - figures) == []


def test_the_plots_are_drawn_from_the_result_files_the_same_twice(tmp_path: Path) -> None:
    results = dict(load_results())
    first = write_plots(results, tmp_path / "a")
    second = write_plots(results, tmp_path / "b")
    assert [path.name for path in first] == [f"{plot.name}.svg" for plot in PLOTS]
    for one, two in zip(first, second, strict=True):
        text = one.read_text()
        assert one.read_bytes() == two.read_bytes(), one.name
        assert "<dc:date>" not in text
    assert stale_plots(results, tmp_path / "a") == []
    sweep = (tmp_path / "a" / "sweep.svg").read_text()  # svg.fonttype none: text stays text
    assert "Source: bench/results/sweep.json" in sweep
    (tmp_path / "a" / "sweep.svg").unlink()
    assert stale_plots(results, tmp_path / "a") == [
        f"{tmp_path / 'a'}/sweep.svg is missing: run python docs/generate.py"
    ]


def test_no_page_docstring_or_message_points_outside_the_repository() -> None:
    pattern = re.compile(r"\.\./shared|shared/reference|method\.md|aprel\.md|ecosystem\.md")
    places = [REPO / "README.md", *DOCS.rglob("*.md"), *(REPO / "prefex_cli").rglob("*.py")]
    places += [*(REPO / "bench").rglob("*.py"), *(REPO / "protocols").glob("*.yaml")]
    outside = [str(path.relative_to(REPO)) for path in places if pattern.search(path.read_text())]
    assert outside == []


def test_every_page_is_in_the_site() -> None:
    site = yaml.safe_load((REPO / "mkdocs.yml").read_text())
    listed: set[str] = set()

    def walk(items: list) -> None:
        for item in items:
            for value in item.values():
                walk(value) if isinstance(value, list) else listed.add(value)

    walk(site["nav"])
    pages = {str(path.relative_to(DOCS)) for path in DOCS.rglob("*.md")}
    assert pages == listed


def test_the_fit_testing_protocol_change_asks_two_family_pairs_after_the_usual_twelve(
    tmp_path: Path,
) -> None:
    """The learner page's YAML block, laid over the paper protocol, loads and does what the
    text says: the first twelve pairs as before, the last two by model information; so does
    its comment for beta fixed (the default schedule for beta fixed, then the family pairs)."""
    (block,) = re.findall(r"```yaml\n(.*?)```", page("learner.md"), flags=re.S)
    change = yaml.safe_load(block)
    paper = yaml.safe_load((REPO / "protocols" / "ramella2024.yaml").read_text())
    merged = {**paper, **change, "learning": {**paper.get("learning", {}), **change["learning"]}}
    path = tmp_path / "fit.yaml"
    path.write_text(yaml.safe_dump(merged))
    spec = load_protocol(path)
    assert spec.comparisons == 14
    schedule = AcquisitionSchedule.parse(spec.learning.acquisition)
    steps = [schedule.name_at(k) for k in range(14)]
    assert steps == ["best_profile_information"] * 12 + ["model_information"] * 2
    (fixed,) = re.findall(r'# "(expected_alignment_lookahead[^"]*)"', block)
    fixed_steps = [AcquisitionSchedule.parse(fixed).name_at(k) for k in range(14)]
    default = AcquisitionSchedule.parse(FIXED_BETA_SCHEDULE)
    assert fixed_steps == [default.name_at(k) for k in range(12)] + ["model_information"] * 2


def _values(value: Any) -> list[float]:
    """Every number held in a result file's figures or table (strings too: table cells)."""
    if isinstance(value, dict):
        return [x for item in value.values() for x in _values(item)]
    if isinstance(value, list):
        return [x for item in value for x in _values(item)]
    if isinstance(value, bool) or value is None:
        return []
    if isinstance(value, int | float):
        return [float(value)]
    return [float(n) for n in re.findall(r"-?\d+(?:\.\d+)?", str(value).replace(",", ""))]


def test_every_measured_figure_in_a_finding_is_one_of_its_files_figures() -> None:
    """A finding is prose written from its run: each decimal it quotes (a measured figure;
    whole numbers are counts, seeds and settings) is one of its own file's figures or table
    cells, at the precision it is quoted (or as a percentage of one)."""
    for name, result in load_results():
        figures = _values([result.get("figures"), result.get("table")])
        for quoted in re.findall(r"(?<![\w.])(\d+\.\d+)(?![\w.])", result.get("finding", "")):
            places, value = len(quoted.split(".")[1]), float(quoted)
            assert any(
                abs(round(x, places) - value) < 1e-9 or abs(round(100 * x, places) - value) < 1e-9
                for x in figures
            ), f"{name}: {quoted} is in the finding but not among the figures"
