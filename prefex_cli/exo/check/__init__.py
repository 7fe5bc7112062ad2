"""``prefex exo check``: the conformance run of a device against the contract.

``probe.py``: the checker's end of the wire (records everything, hides nothing).
``measure.py``: the measurements, plain functions of the recorded telemetry.
``run.py``: the run itself, item by item. ``verdicts.py``: the verdicts and their JSON.
``target.py``: what TARGET names (``tcp://HOST:PORT`` or ``sim``), opened for a check.

May import: the ground floor, the domain and the rest of exo/. No typer or rich.
"""
