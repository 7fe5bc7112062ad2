"""The scan of a finished file through its summary (the mcap library's indexed reader) equals
the linear scan of the same file for any set of topics; a damaged summary is refused (the scan
then reads the file linearly); a crashed file still says what it is in its first records."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prefex_cli.log.channels import CHANNELS, METADATA_RECORD
from prefex_cli.log.scan import (
    FileScan,
    _footer,
    _scan_linear,
    _summary,
    leading_metadata,
    scan_file,
    summary_metadata,
)

from .conftest import Written

TOPICS = sorted(spec.topic for spec in CHANNELS)


@settings(max_examples=30, deadline=None)
@given(topics=st.one_of(st.none(), st.frozensets(st.sampled_from(TOPICS))))
def test_the_summary_scan_equals_the_linear_scan(
    small_session: Written, tmp_path_factory, topics: frozenset[str] | None
) -> None:
    path = tmp_path_factory.mktemp("scan") / "s1.mcap"
    path.write_bytes(small_session.data)
    fast = scan_file(path, topics)
    linear = FileScan(path=str(path), size_bytes=len(small_session.data))
    _scan_linear(io.BytesIO(small_session.data), linear, topics)
    assert fast.complete and linear.complete
    for name in ("messages", "counts", "first_log_time_ns", "last_log_time_ns", "metadata"):
        assert getattr(fast, name) == getattr(linear, name), name
    assert (fast.schemas, fast.channels) == (linear.schemas, linear.channels)
    assert (fast.library, fast.profile) == (linear.library, linear.profile)


def test_a_damaged_summary_is_refused_and_the_file_read_linearly(
    small_file: Path, tmp_path: Path
) -> None:
    data = bytearray(small_file.read_bytes())
    footer, _ = _footer(io.BytesIO(bytes(data)))
    data[footer.summary_start + 30] ^= 0xFF  # inside the first schema record of the summary
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    with pytest.raises(ValueError, match=r"^summary CRC mismatch$"):
        _summary(io.BytesIO(bytes(data)))
    scan, whole = scan_file(damaged), scan_file(small_file)
    assert scan.messages == whole.messages and scan.counts == whole.counts
    assert scan.complete  # its Data End was read: the writer finished it
    assert scan.damage == []  # the damage is in the summary, which the linear scan skips


def test_a_crashed_file_says_what_it_is_in_its_first_records(
    small_file: Path, tmp_path: Path
) -> None:
    whole = summary_metadata(small_file, METADATA_RECORD)
    assert whole is not None and whole["subject"] == "S1" and "session_id" in whole
    data = small_file.read_bytes()
    for kept in (400, len(data) // 3, len(data) - 100):
        cut = tmp_path / f"cut-{kept}.mcap"
        cut.write_bytes(data[:kept])
        assert summary_metadata(cut, METADATA_RECORD) is None  # no summary any more
        assert leading_metadata(cut, METADATA_RECORD) == whole
    header_only = tmp_path / "header-only.mcap"
    header_only.write_bytes(data[:80])  # cut inside the Metadata record
    assert leading_metadata(header_only, METADATA_RECORD) is None
    assert leading_metadata(small_file, "prefex.salvage") is None
