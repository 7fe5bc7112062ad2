"""Offline analysis of session files: from typed records to metrics, figures and the report.

Holds the computation (gait cycles, power and PR, kinematics, motion-capture import (MVNX,
XDF) and alignment, per-subject and group metrics, summary.json) and, in ``render/``, what
turns the metrics into figures, tables and the HTML/Markdown report. ``pipeline.py`` runs both.

May import: the ground floor, the domain (profiles, power, batch, protocol), log/ (the
session-file reader), lsl/ (the names of prefex's LSL streams, to find them in an XDF
recording) and report/ (the report's blocks and figure style, shared with sweep/). Never exo/ or
session/: the analysis reads records, not devices.
"""
