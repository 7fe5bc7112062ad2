"""Offline analysis of session files: gait cycles, power, kinematics, figures, the report."""
