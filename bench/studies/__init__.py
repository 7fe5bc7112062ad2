"""Research studies of the learner: simulated participants, many seeds, figures with their
standard error.

Each module is one study, run from the repository root as a module, for example::

    python -m bench.studies.learning --quick
    python -m bench.studies.models --help

``common`` holds what the studies share (conditions, tuning and report seeds, traces and their
cache, means over seeds); ``calibration`` the calibration tests the studies print. A study
never imports another study's private names: what two studies need lives in ``common``. Every
study ends with one line of JSON, which ``python -m bench.results record NAME -- COMMAND``
keeps as ``bench/results/NAME.json`` for the evaluation page.
"""
