"""Timed sessions: the clock, the state machine, validation and study scripts."""
