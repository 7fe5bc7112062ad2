"""Session options are declared once (session/options.py): the commands, the inheritance on
--resume and by validate, and the file's record all follow the declaration."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
import typer

from prefex_cli.cli.app import app
from prefex_cli.errors import SessionAborted, UsageError
from prefex_cli.log.chain import read_chain
from prefex_cli.log.reader import read_session
from prefex_cli.protocol import ProtocolSpec
from prefex_cli.session import options as declared
from prefex_cli.session.frontend import ScriptedKeys
from prefex_cli.session.jobs import run_session
from prefex_cli.session.options import (
    MAY_CHANGE,
    InValidate,
    OnResume,
    SessionOption,
    SessionOptions,
    settings_from_record,
)
from prefex_cli.session.resume import prepare_resume
from prefex_cli.session.session_settings import ParticipantKind, subject_walker_seed

from .conftest import settings_for


def _params(name: str) -> list[str]:
    root = typer.main.get_command(app)
    context = root.context_class(root, info_name="prefex")
    command = root.get_command(context, name)  # type: ignore[attr-defined]
    return [param.name for param in command.params]


def test_each_command_takes_the_declared_options_in_the_declared_order() -> None:
    session = [o.name for o in declared.SESSION_OPTIONS]
    validate = [o.name for o in declared.SESSION_OPTIONS if o.in_validate is not InValidate.ABSENT]
    at = session.index("familiarize") + 1
    assert _params("session") == ["out", *session[:at], "resume", *session[at:]]
    at = validate.index("fast") + 1
    assert _params("validate") == [
        "session_file",
        "out",
        *validate[:at],
        "allow_incomplete",
        *validate[at:],
    ]


def test_the_options_that_may_change_on_resume_are_the_declared_ones() -> None:
    assert MAY_CHANGE == (
        "--exo (the same kind of device)",
        "--key-file",
        "--familiarize",
        "--overwrite",
    )


def test_an_undeclared_option_is_a_programming_error() -> None:
    with pytest.raises(TypeError, match="no such option colour"):
        SessionOptions(colour="red")


def test_a_new_session_takes_each_default_and_what_is_given(
    demo: ProtocolSpec, tmp_path: Path
) -> None:
    settings = SessionOptions(sim_beta=2.0, lsl_wait=5.0).new_session(demo, tmp_path / "s")
    assert (settings.subject, settings.exo.address, settings.participant.beta) == ("S1", "sim", 2.0)
    assert (settings.lsl_wait_s, settings.fast, settings.seed) == (5.0, False, None)
    assert settings.exo.walker_seed == subject_walker_seed("S1")


def test_an_option_recorded_under_options_is_written_inherited_and_checked(
    demo: ProtocolSpec, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A declaration with ``recorded="options.NAME"`` needs no code of its own: the file
    records it, --resume inherits it and refuses another value, validate takes it."""
    waits = SessionOption(
        "waits",
        ("--waits",),
        float,
        "A test option (the seconds of lsl_wait_s).",
        "lsl_wait_s",
        default=60.0,
        recorded="options.waits",
    )
    monkeypatch.setattr(declared, "SESSION_OPTIONS", (*declared.SESSION_OPTIONS[:-1], waits))
    monkeypatch.setattr(declared, "BY_NAME", {**declared.BY_NAME, "waits": waits})
    first = tmp_path / "first.mcap"
    settings = replace(settings_for(demo, first, ParticipantKind.INTERACTIVE), lsl_wait_s=7.5)
    with pytest.raises(SessionAborted):
        run_session(settings, keys=ScriptedKeys([(12.5, "a"), (26.5, "b"), (31.0, "q")]))
    assert read_session(first).metadata.extra["options"] == {"waits": 7.5}
    plan = prepare_resume(first, tmp_path / "second.mcap", SessionOptions())
    assert plan.settings.lsl_wait_s == 7.5
    assert plan.lock is not None
    plan.lock.release()  # the plan holds the session's lock until its segment is written
    with pytest.raises(UsageError) as refused:
        prepare_resume(first, tmp_path / "second.mcap", SessionOptions(waits=3.0))
    assert str(refused.value) == (
        f"--waits 3 contradicts the session's 7.5 (recorded in {first}); resume with --resume "
        "and --out only"
    )
    chain = read_chain(first)
    validation = settings_from_record(
        chain, SessionOptions(waits=3.0), tmp_path / "v", False, False
    )
    assert validation.lsl_wait_s == 3.0
    assert waits.on_resume is OnResume.INHERITED
