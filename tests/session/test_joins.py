"""Segment joins on the virtual clock: a resumed segment starts after the previous one's last
sample (telemetry and motion capture included), so time never steps back at a join."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

from prefex_cli.log.chain import read_chain
from tests.support.study_day import (
    FAST_PROTOCOL,
    SEEDS,
    first_and_last_ns,
    prefex,
    resume_until_done,
)


def test_no_join_of_a_six_kill_chain_steps_back_in_time(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(FAST_PROTOCOL)
    first = tmp_path / "j.mcap"
    # kills mid-trial: the last messages are telemetry blocks, whose log time is their first
    # sample's (the case that stepped back by about a block)
    run = prefex(
        "session", "-p", protocol, "--subject", "J1", *SEEDS, "--fast", "-o", first,
        failpoint="mid:trial_b:1",
    )  # fmt: skip
    assert run.killed, run.stderr
    points = ["mid:trial_a:2", "mid:trial_b:2", "mid:trial_a:3", "mid:trial_b:3", "mid:gap:4"]
    segments = resume_until_done(first, tmp_path, [*points, None])
    assert len(segments) == 7
    bounds = [b for s in segments if (b := first_and_last_ns(s)) is not None]
    assert len(bounds) >= 6
    steps_back = [(end - start) / 1e9 for (_, end), (start, _) in pairwise(bounds) if start <= end]
    assert steps_back == []
    chain = read_chain(segments[-1])
    assert chain.complete and [r.comparison for r in chain.learning] == [1, 2, 3, 4]
    for previous, segment in pairwise(chain.segments):
        previous_bounds = first_and_last_ns(Path(previous.path))
        if previous_bounds is not None:
            assert segment.metadata.segment.previous_end_ns == previous_bounds[1]
