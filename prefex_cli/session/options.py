"""Every option of ``prefex session`` and ``prefex validate``, declared once.

A :class:`SessionOption` says what the option is (its flags, type, default and help), where
:class:`~prefex_cli.session.session_settings.SessionSettings` holds it, how a resumed segment and a
validation inherit it, and where the session file records it. Everything else derives from
the table :data:`SESSION_OPTIONS`:

- the commands' options (cli/session_cmd.py builds both commands' signatures from it);
- :class:`SessionOptions`, what was given, and :meth:`SessionOptions.new_session`;
- the inheritance on ``--resume`` and by ``validate`` (:func:`settings_from_record`, used by
  session/resume.py), with the options that may change (:data:`MAY_CHANGE`);
- the record in the file of an option recorded under ``options.NAME`` (session/parts.py
  writes :func:`options_record`);
- the docs: the CLI reference and docs/reference/session-options.md (docs/generate.py).

Adding an option is one declaration here, a field of ``SessionSettings``, and the code that
acts on the setting (docs/development.md, "Adding a session option").
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, fields, is_dataclass
from pathlib import Path
from typing import Any

from ..errors import UsageError
from ..exo.plugins import split_spec
from ..log.chain import SessionChain
from ..protocol import ProtocolSpec, load_protocol, recorded_protocol
from ..records.events import Phase, PhaseStart
from ..records.features import FEATURE_NAMES
from ..records.session import ClockKind, ExoKind
from .session_settings import LiveAddress, ParticipantKind, SessionSettings, subject_walker_seed


class OnResume(enum.StrEnum):
    """What ``--resume`` does with an option."""

    INHERITED = "inherited"  # the session's record; another value given is refused
    MAY_CHANGE = "may change"  # given: replaces the record (the new segment records it)
    NOT_RECORDED = "not recorded"  # given each time, else its default


class InValidate(enum.StrEnum):
    """Where ``prefex validate`` takes an option from."""

    SESSION = "the session's"  # the session's record, unless given
    OWN = "its own"  # given, else its default (never the session's)
    ABSENT = "not an option"  # validate has no such option


#: CLI value -> setting (a UsageError naming the flag when it is not one).
Parse = Callable[[Any], Any]
#: The value a chain of segments records (raw, as the file holds it; None: nothing recorded).
Read = Callable[[SessionChain], Any]
#: Refuses a value given with --resume that contradicts the record: (given, recorded, chain).
Refuse = Callable[[Any, Any, SessionChain], None]


@dataclass(frozen=True)
class SessionOption:
    """One option of ``prefex session`` (and ``prefex validate``), declared once."""

    name: str  # the keyword of SessionOptions and of the commands' functions
    flags: tuple[str, ...]  # as typer takes them: ("--protocol", "-p"), ("--fast/--real-time",)
    type: type  # the command line's type (str, int, float, bool, Path)
    help: str
    setting: str  # where SessionSettings holds it: "subject", "participant.seed"
    default: Any = None  # a new session's value when it is not given
    on_resume: OnResume = OnResume.INHERITED
    in_validate: InValidate = InValidate.SESSION
    validate_help: str | None = None  # validate's help, when it says something else
    #: Where the file records it: a dotted path into /prefex/metadata (docs and ``read``);
    #: "options.NAME" is written by :func:`options_record`; None: not recorded.
    recorded: str | None = None
    parse: Parse | None = None
    read: Read | None = None  # how the record is read, when not at the path ``recorded``
    from_record: Callable[[Any], Any] | None = None  # the recorded value -> the setting's
    refuse: Refuse | None = None  # a contradiction check other than "differs from the record"
    resume_note: str = ""  # said after the flag in --resume's list of options that may change
    metavar: str | None = None
    shown_default: str | None = None  # the reference page's default, when not ``default``

    @property
    def flag(self) -> str:
        """The option's name in messages: its first long flag (``--fast`` of --fast/--real-time)."""
        return self.flags[0].split("/")[0]

    def in_command(self, command: str) -> bool:
        return command == "session" or self.in_validate is not InValidate.ABSENT

    def command_help(self, command: str) -> str:
        if command == "validate" and self.validate_help is not None:
            return self.validate_help
        return self.help

    def cli_default(self) -> Any:
        """The command line's default: None for a recorded option (not given: inherited, or
        the default of a new session), the default itself for one the file does not record."""
        return self.default if self.recorded is None else None

    def recorded_value(self, chain: SessionChain) -> Any:
        """The value the session recorded, raw (None: not recorded)."""
        if self.read is not None:
            return self.read(chain)
        if self.recorded is None:
            return None
        return _at_path(chain.metadata, self.recorded)

    def setting_from_record(self, raw: Any) -> Any:
        if raw is None:
            return self.default
        return raw if self.from_record is None else self.from_record(raw)


def _at_path(root: object, path: str) -> Any:
    """The value at a dotted path of a record; a key the record does not declare is looked up
    in its ``extra`` (where a file's ``options`` object is read back)."""
    value: Any = root
    for part in path.split("."):
        if isinstance(value, Mapping):
            value = value.get(part)
        elif hasattr(value, part):
            value = getattr(value, part)
        else:
            value = getattr(value, "extra", {}).get(part)
        if value is None:
            return None
    return value


# ---- what the declarations need: parsing, reading the record, refusing contradictions ----


def _participant(text: str) -> ParticipantKind:
    try:
        return ParticipantKind(text)
    except ValueError:
        valid = ", ".join(k.value for k in ParticipantKind)
        raise UsageError(f"--participant: expected one of {valid}, got {text!r}") from None


def _weights(text: str) -> tuple[float, ...]:
    count = len(FEATURE_NAMES)
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(
            f"--sim-weights: expected {count} comma-separated numbers, got {text!r}"
        ) from None
    if len(values) != count:
        raise UsageError(
            f"--sim-weights: expected {count} comma-separated numbers, got {len(values)}"
        )
    return values


def _recorded_protocol(chain: SessionChain) -> ProtocolSpec:
    return recorded_protocol(chain.metadata, chain.first.path)


def _refuse_protocol(given: ProtocolSpec, recorded: ProtocolSpec, chain: SessionChain) -> None:
    if given.to_dict() != recorded.to_dict():
        raise UsageError(
            f"--protocol {given.source} is not the protocol {chain.first.path} was recorded "
            "with; resume without --protocol"
        )


def _recorded_address(chain: SessionChain) -> str:
    recorded = chain.segments[-1].metadata.exo  # the address the device was last reached at
    return "sim" if recorded.kind is ExoKind.SIM else (recorded.address or "")


def _refuse_other_device(given: str, address: str, chain: SessionChain) -> None:
    # the same plug-in may be reached elsewhere (another tcp:// address), never another one
    if split_spec(given)[0] != split_spec(address)[0]:
        raise UsageError(
            f"--exo {given} contradicts the session's exoskeleton "
            f"({address}, recorded in {chain.first.path}); a resumed session keeps its device"
        )


def _recorded_key_file(chain: SessionChain) -> Path | None:
    key_file = chain.segments[-1].metadata.exo.key_file
    return Path(key_file) if key_file else None


def _recorded_fast(chain: SessionChain) -> bool:
    return chain.metadata.clock is ClockKind.VIRTUAL


def _refuse_other_clock(given: bool, recorded: bool, chain: SessionChain) -> None:
    if given != recorded:
        ran = "on the virtual clock (--fast)" if given is False else "in real time"
        raise UsageError(
            f"--{'fast' if given else 'real-time'}: the session ran {ran} (recorded in "
            f"{chain.first.path}); resume with --resume and --out only"
        )


def _familiarize_again(chain: SessionChain) -> bool:
    """Walk the familiarization again only if it was asked for and the session never got
    past it."""
    if not chain.metadata.familiarize:
        return False
    started = any(
        isinstance(e.data, PhaseStart) and e.data.phase is not Phase.FAMILIARIZATION
        for s in chain.segments
        for e in s.events
    )
    return not started


LSL_HELP = (
    "Publish every event and the telemetry on Lab Streaming Layer (prefex-markers, "
    "prefex-telemetry) for LabRecorder; real time only."
)
LSL_WAIT_HELP = "Seconds to wait for a recorder to connect before the session starts (0: none)."
FOXGLOVE = "--foxglove"
FOXGLOVE_HELP = (
    "Serve the session live to the Foxglove app (Open connection, Foxglove WebSocket, at the "
    "address printed; docs/foxglove.md): every channel of the session file as it is written, "
    "plus live-only derived channels. Alone: 127.0.0.1:8765; --foxglove=PORT or "
    "--foxglove=HOST:PORT (0: any free port). Needs prefex[live]."
)


def _live_address(text: str) -> LiveAddress:
    return LiveAddress.parse(text, FOXGLOVE)


#: Every option of ``prefex session`` and ``prefex validate`` that is a session setting, in
#: the commands' order (``--out``, ``--resume`` and validate's SESSION and --allow-incomplete
#: are the commands' own).
SESSION_OPTIONS: tuple[SessionOption, ...] = (
    SessionOption(
        "protocol",
        ("--protocol", "-p"),
        Path,
        "Protocol file.  [default: the paper's]",
        "protocol",
        validate_help="Protocol file.  [default: the one the session recorded]",
        recorded="protocol",
        parse=load_protocol,
        read=_recorded_protocol,
        refuse=_refuse_protocol,
        shown_default="the paper's (protocols/ramella2024.yaml)",
    ),
    SessionOption(
        "subject",
        ("--subject",),
        str,
        "Subject id, stored in the file.  [default: S1]",
        "subject",
        default="S1",
        validate_help="Subject id.  [default: the session's]",
        recorded="subject",
    ),
    SessionOption(
        "exo",
        ("--exo",),
        str,
        "sim (the built-in simulator), tcp://HOST:PORT (a device running the prefex wire "
        "protocol), hardware:BACKEND[:CONFIG] (the device kit in this process) or an installed "
        "plug-in's NAME[:ARG] (prefex exo list).  [default: sim]",
        "exo.address",
        default="sim",
        on_resume=OnResume.MAY_CHANGE,
        validate_help="sim, tcp://HOST:PORT or a plug-in's NAME[:ARG].  "
        "[default: the session's device]",
        recorded="exo.kind, exo.address",
        read=_recorded_address,
        refuse=_refuse_other_device,
        resume_note=" (the same kind of device)",
    ),
    SessionOption(
        "key_file",
        ("--key-file",),
        Path,
        "Pre-shared key of the device (prefex exo keygen).",
        "exo.key_file",
        on_resume=OnResume.MAY_CHANGE,
        validate_help="Pre-shared key of the device.  [default: the session's]",
        recorded="exo.key_file",
        read=_recorded_key_file,
    ),
    SessionOption(
        "participant",
        ("--participant",),
        str,
        "interactive (the experimenter types the answers) or a simulated one: sim:linear, "
        "sim:power, sim:ideal.  [default: interactive]",
        "participant.kind",
        default=ParticipantKind.INTERACTIVE,
        validate_help="interactive or sim:linear, sim:power, sim:ideal.  [default: the session's]",
        recorded="participant.kind",
        parse=_participant,
        from_record=ParticipantKind,
    ),
    SessionOption(
        "sim_seed",
        ("--sim-seed",),
        int,
        "Seed of the simulated participant and walker.  [default: 0 for the participant; "
        "the walker's derived from --subject]",
        "participant.seed",  # and the walker's: walker_seed() below
        default=0,
        validate_help="Seed of the simulated participant.  [default: the session's]",
        recorded="participant.seed",
        shown_default="0 (the walker's: from the subject id, seeds.walker)",
    ),
    SessionOption(
        "sim_beta",
        ("--sim-beta",),
        float,
        "Rationality of the simulated participant.  [default: 5]",
        "participant.beta",
        default=5.0,
        validate_help="Rationality of the simulated participant.  [default: the session's]",
        recorded="participant.beta",
    ),
    SessionOption(
        "sim_weights",
        ("--sim-weights",),
        str,
        "Hidden weights w1,...,w6 over the features scaled to [0, 1].  "
        "[default: random from --sim-seed]",
        "participant.weights",
        validate_help="Hidden weights w1,...,w6 (scaled features).",
        recorded="participant.given_weights",
        parse=_weights,
        shown_default="drawn from the seed",
    ),
    SessionOption(
        "seed",
        ("--seed",),
        int,
        "Seed of the batch and the learner.  [default: random, recorded in the file]",
        "seed",
        in_validate=InValidate.OWN,
        validate_help="Seed of the validation draws.  [default: random, recorded]",
        recorded="seeds.batch",
        shown_default="random",
    ),
    SessionOption(
        "fast",
        ("--fast/--real-time",),
        bool,
        "Run on the virtual clock, as fast as the machine goes (simulator and simulated "
        "participant only).  [default: real time]",
        "fast",
        default=False,
        validate_help="Virtual clock (simulator and simulated participant only).  "
        "[default: the session's]",
        recorded="clock",
        read=_recorded_fast,
        refuse=_refuse_other_clock,
    ),
    SessionOption(
        "familiarize",
        ("--familiarize/--no-familiarize",),
        bool,
        "Start with the familiarization walk (S skips it).  [default: no]",
        "familiarize",
        default=False,
        on_resume=OnResume.MAY_CHANGE,
        in_validate=InValidate.ABSENT,
        recorded="familiarize",
        read=_familiarize_again,
    ),
    SessionOption(
        "overwrite",
        ("--overwrite",),
        bool,
        "Replace --out if it exists.",
        "overwrite",
        default=False,
        on_resume=OnResume.MAY_CHANGE,
        in_validate=InValidate.OWN,
    ),
    SessionOption(
        "lsl",
        ("--lsl",),
        bool,
        LSL_HELP,
        "lsl",
        default=False,
        on_resume=OnResume.NOT_RECORDED,
        in_validate=InValidate.OWN,
    ),
    SessionOption(
        "lsl_wait",
        ("--lsl-wait",),
        float,
        LSL_WAIT_HELP,
        "lsl_wait_s",
        default=60.0,
        on_resume=OnResume.NOT_RECORDED,
        in_validate=InValidate.OWN,
    ),
    SessionOption(
        "foxglove",
        (FOXGLOVE,),
        str,
        FOXGLOVE_HELP,
        "foxglove",
        on_resume=OnResume.NOT_RECORDED,
        in_validate=InValidate.OWN,
        parse=_live_address,
        metavar="[=[HOST:]PORT]",
        shown_default="not served",
    ),
)

BY_NAME = {option.name: option for option in SESSION_OPTIONS}

#: Options that may differ from what the session recorded (a device's new address, a new key).
MAY_CHANGE = tuple(
    o.flag + o.resume_note for o in SESSION_OPTIONS if o.on_resume is OnResume.MAY_CHANGE
)


def command_options(command: str) -> tuple[SessionOption, ...]:
    """The declared options ``prefex session`` or ``prefex validate`` takes, in order."""
    return tuple(o for o in SESSION_OPTIONS if o.in_command(command))


class SessionOptions:
    """What the experimenter gave for a session or a validation, by declared name; an option
    not given (or None) is absent: a new session takes its default, a resumed one its record."""

    __slots__ = ("_given",)

    def __init__(self, **given: Any) -> None:
        unknown = sorted(set(given) - set(BY_NAME))
        if unknown:
            raise TypeError(f"SessionOptions: no such option {', '.join(unknown)}")
        self._given = {name: value for name, value in given.items() if value is not None}

    @classmethod
    def parse(cls, values: Mapping[str, Any]) -> SessionOptions:
        """From the command line's values: each given one through its declaration's parse."""
        parsed = {}
        for name, value in values.items():
            option = BY_NAME[name]
            given = value is not None and value != option.cli_default()
            parsed[name] = option.parse(value) if given and option.parse else value
        return cls(**parsed)

    def given(self, name: str) -> Any:
        """The value given for the option ``name``, None when it was not given."""
        return self._given.get(name)

    def __repr__(self) -> str:
        return f"SessionOptions({', '.join(f'{k}={v!r}' for k, v in self._given.items())})"

    def new_session(
        self, protocol: ProtocolSpec, out: Path, overwrite: bool = False
    ) -> SessionSettings:
        """The settings of a session started afresh: each option given, else its default
        (``protocol`` where --protocol was not given)."""
        values = {}
        for option in SESSION_OPTIONS:
            given = self.given(option.name)
            values[option.setting] = option.default if given is None else given
        values["protocol"] = self.given("protocol") or protocol
        values["overwrite"] = bool(values["overwrite"]) or overwrite
        sim_seed = self.given("sim_seed")
        values["exo.walker_seed"] = (
            subject_walker_seed(values["subject"]) if sim_seed is None else sim_seed
        )
        return build_settings(values, out)


def settings_from_record(
    chain: SessionChain, options: SessionOptions, out: Path, overwrite: bool, strict: bool
) -> SessionSettings:
    """The settings the session recorded, for a job that continues it (``strict``: an option
    that contradicts the record is refused, only the MAY_CHANGE ones replace it) or follows
    it, like its validation (where it takes an option from: ``in_validate``)."""
    values = {}
    for option in SESSION_OPTIONS:
        given = options.given(option.name)
        if option.on_resume is OnResume.NOT_RECORDED or (
            not strict and option.in_validate is InValidate.OWN
        ):
            value = option.default if given is None else given
        else:
            raw = option.recorded_value(chain)
            if given is not None and strict:
                _refuse(option, given, raw, chain)
            replaces = not strict or option.on_resume is OnResume.MAY_CHANGE
            value = given if given is not None and replaces else option.setting_from_record(raw)
        values[option.setting] = value
    values["overwrite"] = bool(values["overwrite"]) or overwrite
    sim_seed = None if strict else options.given("sim_seed")
    values["exo.walker_seed"] = (chain.metadata.seeds.walker or 0) if sim_seed is None else sim_seed
    return build_settings(values, out)


def _refuse(option: SessionOption, given: Any, raw: Any, chain: SessionChain) -> None:
    if option.refuse is not None:
        option.refuse(given, raw, chain)
    elif option.on_resume is OnResume.INHERITED and given != raw:
        raise UsageError(
            f"{option.flag} {_shown(given)} contradicts the session's {_shown(raw)} "
            f"(recorded in {chain.first.path}); resume with --resume and --out only"
        )


def _shown(value: object) -> str:
    if isinstance(value, bool):
        return "given" if value else "not given"
    if isinstance(value, tuple):
        return ",".join(f"{v:g}" for v in value)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def build_settings(values: Mapping[str, Any], out: Path) -> SessionSettings:
    """SessionSettings from values by setting path ("participant.seed"): each nested settings
    object is made from its fields first, then the whole."""
    top: dict[str, Any] = {"out": out}
    nested: dict[str, dict[str, Any]] = {}
    for path, value in values.items():
        head, _, rest = path.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            top[head] = value
    for field in fields(SessionSettings):
        if field.name in nested and is_dataclass(field.default):
            made: Any = type(field.default)
            top[field.name] = made(**nested[field.name])
    return SessionSettings(**top)


def setting_value(settings: SessionSettings, option: SessionOption) -> Any:
    value: Any = settings
    for part in option.setting.split("."):
        value = getattr(value, part)
    return value


def options_record(settings: SessionSettings) -> dict[str, Any]:
    """What the file's ``options`` object records: every option declared as recorded under
    ``options.NAME``, by name (its value as JSON: a path as its text)."""
    return {
        o.name: _jsonable(setting_value(settings, o))
        for o in SESSION_OPTIONS
        if o.recorded == f"options.{o.name}"
    }


def _jsonable(value: Any) -> Any:
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, enum.Enum):
        return value.value
    if isinstance(value, tuple):
        return list(value)
    return value


def reference_rows() -> Iterator[tuple[str, ...]]:
    """docs/reference/session-options.md's rows: flag, a new session's default, what --resume
    does, where validate takes it from, where the file records it, meaning."""
    for o in SESSION_OPTIONS:
        default = o.shown_default or _shown_default(o.default)
        yield (
            " / ".join(o.flags[0].split("/")),
            default,
            o.on_resume.value + o.resume_note,
            o.in_validate.value,
            o.recorded or "not recorded",
            o.help,
        )


def _shown_default(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "no" if not value else "yes"
    if isinstance(value, enum.Enum):
        return str(value.value)
    return f"{value:g}" if isinstance(value, float) else str(value)
