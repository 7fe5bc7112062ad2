"""Performance benches: speed, robustness and the devices, measured against their targets.

Each module is one bench, run from the repository root as a module, for example::

    python -m bench.performance.startup            # the everyday commands against their budgets
    python -m bench.performance.simulator --quick  # a short run

Most take ``--quick`` (a short run) and ``--help``; each prints a table or a line per run and
ends with one line of JSON, which ``python -m bench.results record NAME -- COMMAND`` keeps as
``bench/results/NAME.json`` for the evaluation page. The modules: start-up (``startup``), the
simulated device (``simulator``), a whole session and its file (``session``, ``log``,
``analysis``), the link and its defences (``link``, ``flood``), the live outputs (``lsl``,
``foxglove``), damaged and failed writes (``damage``, ``write_failures``, ``joins``), the
device kit and routes (``hardware_loop``, ``exo_check``, ``device_day``), the sweep's scaling
(``sweep_scaling``) and the test suite on a busy machine (``busy_suite``).
"""
