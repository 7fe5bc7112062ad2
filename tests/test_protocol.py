"""Protocol files: the shipped ones load; bad ones give exact one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from prefex_cli.cli.app import app
from prefex_cli.errors import ProtocolError
from prefex_cli.protocol import TOP_LEVEL_KEYS, ProtocolSpec, load_protocol, protocol_from_text
from prefex_cli.protocol.ranges import RANGES
from prefex_cli.session.script import load_script
from prefex_cli.sweep.sweep_file import load_sweep
from prefex_cli.yaml_section import Bound

runner = CliRunner()


def test_paper_protocol_has_every_paper_value(paper_protocol_path: Path) -> None:
    spec = load_protocol(paper_protocol_path)
    assert spec == ProtocolSpec(
        name="ramella2024", description=spec.description
    )  # the defaults are the paper's
    assert spec.batch_size == 40 and spec.comparisons == 12
    assert (spec.timing.trial_s, spec.timing.gap_s) == (20.0, 5.0)
    assert spec.familiarization.duration_s == 600.0
    assert spec.familiarization.profile.features == (7.0, 10.0, 15.0, 7.0, 60.0, 15.0)
    assert (spec.validation.torque_delta_nm, spec.validation.time_delta_pct) == (2.0, 7.0)
    assert spec.treadmill_speed_m_s == 1.1
    assert (spec.control_rate_hz, spec.mocap_rate_hz) == (500.0, 100.0)
    assert spec.features.low.tolist() == [5.0, 10.0, 10.0, 5.0, 55.0, 10.0]
    assert spec.features.high.tolist() == [8.0, 20.0, 20.0, 8.0, 65.0, 20.0]


def test_demo_protocol_runs_in_under_a_minute_of_comparisons(demo_protocol_path: Path) -> None:
    spec = load_protocol(demo_protocol_path)
    assert spec.batch_size == 12 and spec.comparisons == 4
    assert spec.comparisons * spec.timing.comparison_s <= 60.0


def test_show_round_trips(paper_protocol_path: Path) -> None:
    result = runner.invoke(app, ["protocol", "show", str(paper_protocol_path)])
    assert result.exit_code == 0
    again = protocol_from_text(result.stdout, "shown.yaml")
    assert again == load_protocol(paper_protocol_path)


def test_check_summarizes(demo_protocol_path: Path) -> None:
    result = runner.invoke(app, ["protocol", "check", str(demo_protocol_path)])
    assert result.exit_code == 0
    assert result.stdout.splitlines()[0] == f"{demo_protocol_path}: OK, protocol 'demo'"


BAD = [
    ("timing:\n  trial_s: -3\n", "timing.trial_s: expected a number in [1, 600] s, got -3"),
    ("timing:\n  gap_s: 0\n", "timing.gap_s: expected a number in [0.5, 600] s, got 0"),
    (
        "timing:\n  trial_s: twenty\n",
        "timing.trial_s: expected a number in [1, 600] s, got 'twenty'",
    ),
    ("comparisons: 12.5\n", "comparisons: expected a whole number in [1, 100], got 12.5"),
    ("comparisons: 0\n", "comparisons: expected a whole number in [1, 100], got 0"),
    ("batch:\n  size: 40\n  sise: 3\n", "batch.sise: unknown key (known keys here: size)"),
    (
        "colour: blue\n",
        "colour: unknown key (known keys here: batch, comparisons, description, "
        "familiarization, features, format_version, learning, name, rates, safety, shape, timing, "
        "treadmill, validation)",
    ),
    (
        "features:\n  ranges:\n    extension_peak_torque: [8.0, 5.0]\n",
        "features.ranges.extension_peak_torque: min 8 is above max 5",
    ),
    (
        "features:\n  ranges:\n    flexion_peak_time: [55.0]\n",
        "features.ranges.flexion_peak_time: expected [min, max], got [55]",
    ),
    (
        "features:\n  ranges:\n    knee_torque: [1, 2]\n",
        "features.ranges.knee_torque: unknown key (known keys here: extension_peak_time, "
        "extension_peak_torque, extension_rise_time, flexion_peak_time, flexion_peak_torque, "
        "flexion_rise_time)",
    ),
    (
        "features:\n  grid_step: 1.0\n  ranges:\n    extension_peak_torque: [5, 5]\n"
        "    extension_peak_time: [10, 10]\n    extension_rise_time: [10, 11]\n"
        "    flexion_peak_torque: [5, 5]\n    flexion_peak_time: [60, 60]\n"
        "    flexion_rise_time: [10, 11]\n",
        "batch.size: expected at most 4 (the distinct profiles on the grid), got 40",
    ),
    (
        "safety:\n  torque_limit_nm: 40\n",
        "safety.torque_limit_nm: expected a number in (0, 32] Nm, got 40",
    ),
    (
        "safety:\n  torque_limit_nm: 6\n",
        "safety.torque_limit_nm: expected at least 8 Nm (the largest peak torque in "
        "features.ranges), got 6.0",
    ),
    ("timing: [1, 2]\n", "timing: expected a mapping, got [1, 2]"),
    (
        "learning:\n  acquisition: guess\n",
        "learning.acquisition: expected one of best_profile_information, mutual_information, "
        "volume_removal, thompson, disagreement, random, best_pair_information, "
        "expected_alignment, decision_value, expected_alignment_lookahead, model_information, "
        "auto, or stages "
        "name:queries then a last name (e.g. 'expected_alignment:6, best_profile_information'), "
        "got 'guess'",
    ),
    (
        "learning:\n  acquisition: 'expected_alignment:0, random'\n",
        "learning.acquisition: expected one of best_profile_information, mutual_information, "
        "volume_removal, thompson, disagreement, random, best_pair_information, "
        "expected_alignment, decision_value, expected_alignment_lookahead, model_information, "
        "auto, or stages "
        "name:queries then a last name (e.g. 'expected_alignment:6, best_profile_information'), "
        "got 'expected_alignment:0, random'",
    ),
    ("learning:\n  beta: -1\n", "learning.beta: expected a positive number, got -1"),
    (
        "learning:\n  beta: sometimes\n",
        "learning.beta: expected a positive number or 'infer', got 'sometimes'",
    ),
    (
        "validation:\n  groups: [peak_torques, knees]\n",
        "validation.groups[1]: expected one of peak_torques, peak_times, rise_times, got 'knees'",
    ),
    (
        "validation:\n  signs: maybe\n",
        "validation.signs: expected one of random, plus, minus, got 'maybe'",
    ),
    ("shape:\n  smoothing: cubic\n", "shape.smoothing: expected one of c1, c2, got 'cubic'"),
    (
        "shape:\n  extension_fall_pct: 45\n",
        "shape: expected lobes that cannot overlap at their peaks (extension ends by 65 %GC, "
        "flexion peaks from 55 %GC)",
    ),
    (
        "learning:\n  exclude_asked: yes please\n",
        "learning.exclude_asked: expected true or false, got 'yes please'",
    ),
    (
        "format_version: 2\n",
        "format_version: expected 1 or lower (this file is for a newer prefex), got 2",
    ),
    (
        "timing:\n  trial_s: 20\n answer_s: 3\n",
        # libyaml's C parser's words (prefex parses with it when it is installed)
        "malformed YAML at line 3, column 2: did not find expected key",
    ),
    ("- a\n- list\n", "expected a mapping of keys at the top level, got a list"),
    ("", "the file is empty; expected a mapping of keys"),
    (
        "familiarization:\n  profile:\n    flexion_peak_torque: -7\n",
        "familiarization.profile.flexion_peak_torque: expected a number within "
        "features.ranges.flexion_peak_torque [5, 8] Nm, got -7",
    ),
    ("rates:\n  control_hz: 5\n", "rates.control_hz: expected a number in [50, 2000] Hz, got 5"),
]


@pytest.mark.parametrize(("text", "message"), BAD, ids=[m.split(":")[0] for _, m in BAD])
def test_bad_protocol_files_give_exact_messages(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "x.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ProtocolError) as caught:
        load_protocol(path)
    expected = f"{path}: {message}"
    assert str(caught.value) == expected
    result = runner.invoke(app, ["protocol", "check", str(path)])
    assert result.exit_code == 1
    assert result.stderr.strip() == f"Error: {expected}"
    assert "Traceback" not in result.output


def test_missing_file_and_directory(tmp_path: Path) -> None:
    with pytest.raises(ProtocolError, match=r"nope\.yaml: no such file$"):
        load_protocol(tmp_path / "nope.yaml")
    with pytest.raises(ProtocolError, match="expected a YAML file, got a directory"):
        load_protocol(tmp_path)


def test_every_key_of_the_paper_file_is_commented(paper_protocol_path: Path) -> None:
    lines = paper_protocol_path.read_text().splitlines()
    document = yaml.safe_load("\n".join(lines))
    assert document["batch"]["size"] == 40
    for line in lines:
        stripped = line.strip()
        if (
            stripped
            and not stripped.startswith("#")
            and stripped.endswith(":") is False
            and ":" in stripped
            and not stripped.startswith("- ")
        ):
            key = stripped.split(":")[0]
            if key not in {
                "name",
                "description",
                "extension_peak_torque",
                "extension_peak_time",
                "extension_rise_time",
                "flexion_peak_torque",
                "flexion_peak_time",
                "flexion_rise_time",
            }:
                assert "#" in line, f"uncommented key: {line}"


# -- the documented range of every value -------------------------------------------------------

REPO = Path(__file__).resolve().parents[1]
WHOLE_NUMBERS = {"batch.size", "comparisons", "validation.repeats"}


def file_setting(key_path: str, value: str) -> str:
    """A protocol file that sets ``key_path`` (``timing.trial_s``) to the YAML ``value``."""
    *sections, key = key_path.split(".")
    lines = [f"{'  ' * depth}{name}:" for depth, name in enumerate(sections)]
    return "\n".join([*lines, f"{'  ' * len(sections)}{key}: {value}"]) + "\n"


def outside(key_path: str, bound: Bound) -> list[str]:
    """YAML values just outside ``bound`` on each side, and 1e308 for real numbers."""
    if key_path in WHOLE_NUMBERS:
        return [str(int(bound.low) - 1), str(int(bound.high) + 1)]
    below = bound.low if bound.low_open else bound.low - 1
    return [repr(float(below)), repr(float(bound.high) + 1), "1.0e+308"]


RANGE_CASES = [(key, value) for key, bound in RANGES.items() for value in outside(key, bound)]


@pytest.mark.parametrize(("key_path", "value"), RANGE_CASES)
def test_a_value_outside_its_documented_range_is_refused(
    tmp_path: Path, key_path: str, value: str
) -> None:
    path = tmp_path / "x.yaml"
    path.write_text(file_setting(key_path, value), encoding="utf-8")
    kind = "a whole number" if key_path in WHOLE_NUMBERS else "a number"
    got = yaml.safe_load(value)
    expected = f"{path}: {key_path}: expected {kind} in {RANGES[key_path]}, got {got}"
    with pytest.raises(ProtocolError) as caught:
        load_protocol(path)
    assert str(caught.value) == expected
    result = runner.invoke(app, ["protocol", "check", str(path)])
    assert result.exit_code == 1 and result.stderr.strip() == f"Error: {expected}"


@pytest.mark.parametrize(
    ("feature", "interval", "bound"),
    [
        ("extension_peak_torque", "[5, 33]", "[0, 32] Nm"),
        ("flexion_peak_torque", "[-1, 8]", "[0, 32] Nm"),
        ("extension_peak_time", "[10, 1.0e+308]", "[0, 100] %GC"),
        ("flexion_peak_time", "[-5, 65]", "[0, 100] %GC"),
        ("extension_rise_time", "[0, 20]", "(0, 100] %GC"),
        ("flexion_rise_time", "[10, 101]", "(0, 100] %GC"),
    ],
)
def test_a_feature_range_outside_what_the_feature_may_be_is_refused(
    tmp_path: Path, feature: str, interval: str, bound: str
) -> None:
    path = tmp_path / "x.yaml"
    path.write_text(f"features:\n  ranges:\n    {feature}: {interval}\n", encoding="utf-8")
    low, high = yaml.safe_load(interval)
    with pytest.raises(ProtocolError) as caught:
        load_protocol(path)
    assert str(caught.value) == (
        f"{path}: features.ranges.{feature}: expected [min, max] within {bound}, "
        f"got [{low:g}, {high:g}]"
    )


CROSS_CHECKS = [
    (
        "familiarization:\n  profile:\n    extension_peak_torque: 40\n",
        "familiarization.profile.extension_peak_torque: expected a number within "
        "features.ranges.extension_peak_torque [5, 8] Nm, got 40",
    ),
    (
        "familiarization:\n  profile:\n    flexion_rise_time: 1.0e+308\n",
        "familiarization.profile.flexion_rise_time: expected a number within "
        "features.ranges.flexion_rise_time [10, 20] %GC, got 1e+308",
    ),
    (
        "features:\n  ranges:\n    extension_peak_time: [12, 20]\n",
        "familiarization.profile.extension_peak_time: expected a number within "
        "features.ranges.extension_peak_time [12, 20] %GC (the default; the file sets none), "
        "got 10.0",
    ),
    (
        "timing:\n  trial_s: 1.5\nsafety:\n  ramp_s: 1.0\n",
        "timing.trial_s: expected at least 2 s (twice safety.ramp_s: assistance ramps on and "
        "off within a trial), got 1.5",
    ),
    (
        "comparisons: 100\ntiming:\n  trial_s: 600\n",
        "timing: expected a study day of at most 8 h: familiarization 600 s + 100 + 3 "
        "comparisons of 1210 s is 34.8 h",
    ),
    (
        "features:\n  ranges:\n    flexion_peak_time: [55, 75]\n"
        "validation:\n  time_delta_pct: 30\n",
        "validation.time_delta_pct: expected at most 25 %GC (features.ranges.flexion_peak_time "
        "reaches 75 %GC, and a perturbed peak_times must stay within 100 %GC), got 30.0",
    ),
    ("description: [a, list]\n", "description: expected a text, got a list"),
]


@pytest.mark.parametrize(("text", "message"), CROSS_CHECKS, ids=[m[:40] for _, m in CROSS_CHECKS])
def test_values_that_do_not_fit_together_are_refused(
    tmp_path: Path, text: str, message: str
) -> None:
    path = tmp_path / "x.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ProtocolError) as caught:
        load_protocol(path)
    assert str(caught.value) == f"{path}: {message}"


# -- sections left out ---------------------------------------------------------------------------


@pytest.mark.parametrize("key", TOP_LEVEL_KEYS)
def test_a_missing_section_says_which_defaults_were_taken(
    tmp_path: Path, paper_protocol_path: Path, key: str
) -> None:
    document = yaml.safe_load(paper_protocol_path.read_text(encoding="utf-8"))
    del document[key]
    path = tmp_path / "x.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    spec = load_protocol(path)
    assert spec.defaults_taken == (key,)
    result = runner.invoke(app, ["protocol", "check", str(path)])
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    index = lines.index("Not in the file, defaults taken:")
    assert lines[index + 1 :] == [f"  {key}: {shown_default(spec, key)}"]
    strict = runner.invoke(app, ["protocol", "check", "--strict", str(path)])
    assert strict.exit_code == 1
    assert strict.stderr.strip() == (
        f"Error: {path}: not in the file: {key} (--strict takes no defaults; "
        f"`prefex protocol show {path}` prints every value to copy in)"
    )


def shown_default(spec: ProtocolSpec, key: str) -> str:
    value = spec.to_dict()[key]
    if isinstance(value, dict):
        return yaml.safe_dump(value, default_flow_style=True, sort_keys=False, width=10**6).strip()
    return repr(value) if isinstance(value, str) else str(value)


def test_the_timing_defaults_are_spelled_out(tmp_path: Path) -> None:
    path = tmp_path / "x.yaml"
    path.write_text("name: x\ncomparisons: 3\n", encoding="utf-8")
    result = runner.invoke(app, ["protocol", "check", str(path)])
    assert "  timing: {trial_s: 20.0, gap_s: 5.0, answer_s: 5.0}" in result.stdout.splitlines()


def test_the_paper_protocol_is_complete(paper_protocol_path: Path) -> None:
    assert load_protocol(paper_protocol_path).defaults_taken == ()
    result = runner.invoke(app, ["protocol", "check", "--strict", str(paper_protocol_path)])
    assert result.exit_code == 0 and "Not in the file" not in result.stdout


# -- the shipped files ---------------------------------------------------------------------------


@pytest.mark.parametrize("folder", ["protocols", "prefex_cli/protocols"])
def test_the_shipped_protocols_and_study_day_still_load(folder: str) -> None:
    shipped = sorted((REPO / folder).glob("*.yaml"))
    assert [p.name for p in shipped] == [
        "demo.yaml",
        "ramella2024-day.yaml",
        "ramella2024-sweep.yaml",
        "ramella2024.yaml",
    ]
    for path in shipped:
        if path.name.endswith("-day.yaml"):
            assert load_script(path).protocol == load_protocol(path.parent / "ramella2024.yaml")
        elif path.name.endswith("-sweep.yaml"):
            assert load_sweep(path).cells  # (tests/sweep checks what it holds)
        else:
            load_protocol(path)
        assert path.read_bytes() == (REPO / "protocols" / path.name).read_bytes()


def numeric_leaves(node: object, path: str = "") -> list[tuple[str, list[str | int]]]:
    """(dotted key path, address in the document) of every number in a protocol document."""
    found: list[tuple[str, list[str | int]]] = []
    if isinstance(node, dict):
        for key, value in node.items():
            for dotted, address in numeric_leaves(value, f"{path}.{key}" if path else key):
                found.append((dotted, [key, *address]))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            for dotted, address in numeric_leaves(value, path):
                found.append((dotted, [index, *address]))
    elif isinstance(node, int | float) and not isinstance(node, bool):
        found.append((path, []))
    return found


def test_no_number_of_the_paper_protocol_passes_as_1e308(
    tmp_path: Path, paper_protocol_path: Path
) -> None:
    """The issue's mutation: each number of the paper's file (outside learning:) set to 1e308
    is refused with a message naming its key."""
    document = yaml.safe_load(paper_protocol_path.read_text(encoding="utf-8"))
    leaves = [leaf for leaf in numeric_leaves(document) if not leaf[0].startswith("learning")]
    assert len(leaves) >= 30
    for dotted, address in leaves:
        mutated = yaml.safe_load(paper_protocol_path.read_text(encoding="utf-8"))
        parent = mutated
        for step in address[:-1]:
            parent = parent[step]
        parent[address[-1]] = 1e308
        path = tmp_path / "x.yaml"
        path.write_text(yaml.safe_dump(mutated), encoding="utf-8")
        with pytest.raises(ProtocolError) as caught:
            load_protocol(path)
        assert str(caught.value).startswith(f"{path}: {dotted}"), (dotted, str(caught.value))
