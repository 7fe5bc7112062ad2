"""The beta prior earlier sessions call for: their answers read back, then
:mod:`prefex_cli.learning.population`'s fit (``prefex protocol prior``).

Each session counts once, however many segments it was recorded in and however many of them
are given (segments are found and joined as ``prefex analyze`` joins them); validation files
and sessions without an answer are skipped and said so. The answers are each session's final
ones (an answer changed in the answer phase counts as changed), on the batch and the feature
ranges its own file recorded.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..batch import Batch
from ..errors import PrefexError, UsageError
from ..learning.likelihood import answer_code
from ..learning.population import BetaPriorFit, beta_log_evidence, fit_beta_prior, sphere_draws
from ..log.chain import SegmentIdentity, SessionChain, read_chain
from ..protocol import recorded_protocol
from ..records.features import FEATURE_NAMES
from ..records.session import SessionKind
from .inputs import collect_files


@dataclass(frozen=True)
class PriorFromSessions:
    """The fit, the sessions it used (subject and first segment's path), how many of them a
    simulated participant answered (a person's answers on a simulated exoskeleton still say
    something about people), how many validation files were passed over, and the files that
    could not be used, with the reason."""

    fit: BetaPriorFit
    sessions: tuple[tuple[str, str], ...]
    simulated: int
    validations: int
    skipped: tuple[str, ...]  # one line each, naming the file


def session_answers(chain: SessionChain) -> tuple[NDArray[np.float64], list[int], float]:
    """(phi_i - phi_j of each answered pair (K, 6) on scaled features, answer codes, the
    protocol's equal_delta) of one session."""
    metadata = chain.metadata
    protocol = recorded_protocol(metadata, chain.paths[0])
    features = protocol.features.scale(Batch.recorded(metadata.batch, 0).features())
    answers = chain.answers()
    differences = np.array(
        [features[a.pair[0]] - features[a.pair[1]] for a in answers], dtype=float
    ).reshape(len(answers), len(FEATURE_NAMES))
    return differences, [answer_code(a.answer) for a in answers], protocol.learning.equal_delta


def prior_from_sessions(
    paths: Iterable[str | Path], progress: Callable[[int, int], None] | None = None
) -> PriorFromSessions:
    """Read every session among ``paths`` (files or folders) and fit the beta prior of the
    next participant; UsageError when not one session with answers is among them.
    ``progress(done, total)`` after each file."""
    files, problems = collect_files(paths)
    skipped = [f"{path}: {problem}" for path, problem in problems]
    seen: dict[str, tuple[str, str]] = {}
    draws = sphere_draws(len(FEATURE_NAMES))
    rows: list[NDArray[np.float64]] = []
    answers = simulated = validations = 0
    for done, path in enumerate(files, start=1):
        try:
            identity = SegmentIdentity.of(path)  # its metadata alone, before reading records
            if identity.kind is not SessionKind.SESSION:
                validations += 1
            elif identity.session_id and identity.session_id in seen:
                pass  # another segment of a session already counted
            else:
                chain = read_chain(path)
                session = chain.metadata.segment.session_id or chain.paths[0]
                differences, codes, delta = session_answers(chain)
                if not codes:
                    skipped.append(f"{path}: no comparison answered")
                else:
                    rows.append(beta_log_evidence(differences, codes, delta, draws))
                    seen[session] = (chain.subject, chain.paths[0])
                    answers += len(codes)
                    simulated += chain.metadata.participant.simulated  # who answered
        except PrefexError as exc:
            skipped.append(str(exc))  # names the file
        if progress is not None:
            progress(done, len(files))
    if not rows:
        if skipped:
            why = skipped[0] + (f"; and {len(skipped) - 1} more" if len(skipped) > 1 else "")
        else:
            why = f"only {validations} validation file(s)" if validations else "no files"
        raise UsageError(f"no learning session with answers among the files given ({why})")
    fit = fit_beta_prior(np.array(rows), answers)
    return PriorFromSessions(fit, tuple(seen.values()), simulated, validations, tuple(skipped))
