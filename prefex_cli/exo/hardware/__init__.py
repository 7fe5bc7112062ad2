"""The device kit: prefex's controller, limits, phase estimation and telemetry around a
hardware backend that supplies only physical input and output (``backend.py``, ``kit.py``),
and prefex's own backends (``walker_backend.py``: a simulated pair of motors on the walker;
``opensourceleg_backend.py``: actuators through the opensourceleg library).

May import: the ground floor, the domain and the rest of exo/ (sim/ for the controller and
the estimator); opensourceleg only inside its backend, when that backend is opened.
"""
