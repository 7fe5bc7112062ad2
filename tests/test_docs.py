"""The documentation tells the truth: generated pages are what the code gives, every figure on
the evaluation page is in a committed result file, no page points outside the repository, and
the examples in the pages do what their text says."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import yaml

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
