"""Batch files: the JSON and CSV a batch is written as and read back from."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import orjson

from .batch import Batch
from .errors import ProtocolError
from .profiles import FEATURE_NAMES, TorqueProfile
from .protocol import ProtocolSpec


def batch_json(spec: ProtocolSpec, batch: Batch) -> str:
    """``{"protocol": name, "seed": n, "profiles": [{"id": i, <six features>}, ...]}``."""
    document = {"protocol": spec.name, "seed": batch.seed, "profiles": batch.as_records()}
    return orjson.dumps(document, option=orjson.OPT_INDENT_2).decode() + "\n"


def batch_csv(batch: Batch) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["id", *FEATURE_NAMES])
    for profile in batch.profiles:
        writer.writerow([profile.id, *(f"{v:g}" for v in profile.features)])
    return buffer.getvalue()


def read_batch_json(path: Path) -> Batch:
    """Read a batch written by ``prefex batch`` (errors name the file and the field)."""
    source = str(path)
    try:
        document = orjson.loads(path.read_bytes())
    except FileNotFoundError:
        raise ProtocolError(source, "", "no such file", show_got=False) from None
    except orjson.JSONDecodeError as exc:
        raise ProtocolError(source, "", f"expected JSON ({exc})", show_got=False) from None
    if not isinstance(document, dict) or not isinstance(document.get("profiles"), list):
        raise ProtocolError(source, "profiles", "expected a list of profiles", show_got=False)
    profiles = []
    for index, record in enumerate(document["profiles"]):
        missing = [name for name in FEATURE_NAMES if name not in record]
        if missing:
            raise ProtocolError(source, f"profiles[{index}]", "missing "
                                + ", ".join(missing), show_got=False)
        profiles.append(TorqueProfile.from_mapping(record, id=index))
    return Batch(tuple(profiles), int(document.get("seed", 0)))
