"""The writer on a stream that stops taking bytes (a full disk): the first failure is one
SessionWriteError, every later write is dropped without a second error (the session's way out
logs why it stopped), and what was flushed before stays readable."""

from __future__ import annotations

import errno
import io
from pathlib import Path

import pytest

from prefex_cli.errors import SessionWriteError
from prefex_cli.log.reader import read_session
from prefex_cli.log.writer import SessionWriter
from prefex_cli.records.events import Abort, SessionStart
from tests.log.conftest import SMALL
from tests.support.synthetic_log import ORIGIN_NS, synthetic_metadata


class FillingStream(io.BytesIO):
    """A stream that fails every write with ENOSPC once ``full``."""

    full = False

    def write(self, data: bytes) -> int:  # type: ignore[override]
        if self.full:
            raise OSError(errno.ENOSPC, "No space left on device")
        return super().write(data)


def test_the_first_failure_is_one_error_and_later_writes_are_dropped() -> None:
    stream = FillingStream()
    writer = SessionWriter(stream, synthetic_metadata(SMALL), name="s.mcap")
    writer.event(SessionStart("session", "S1"), ORIGIN_NS)
    writer.flush()
    flushed = stream.getvalue()
    stream.full = True
    with pytest.raises(SessionWriteError) as caught:
        writer.event(Abort("one"), ORIGIN_NS + 1)
        writer.flush()
    assert str(caught.value) == "s.mcap: cannot be written (No space left on device)"
    assert writer.failure is caught.value
    writer.event(Abort("two"), ORIGIN_NS + 2)  # dropped: no second error
    writer.flush()
    writer.close()  # only closes: the caller was told once
    assert writer.closed and stream.getvalue() == flushed


def test_a_failure_finishing_the_file_is_raised_once_and_the_records_stay_readable(
    tmp_path: Path,
) -> None:
    stream = FillingStream()
    writer = SessionWriter(stream, synthetic_metadata(SMALL), name="s.mcap")
    writer.event(SessionStart("session", "S1"), ORIGIN_NS)
    writer.flush()
    stream.full = True
    with pytest.raises(SessionWriteError):
        writer.close()  # the summary does not fit
    writer.close()  # closed already: nothing more
    path = tmp_path / "s.mcap"
    path.write_bytes(stream.getvalue())
    data = read_session(path)
    assert data.truncated
    assert [type(e.data) for e in data.events] == [SessionStart]
