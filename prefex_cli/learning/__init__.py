"""The preference-learning core: belief, likelihood, acquisitions, the Learner, its settings.

No I/O. May import: the ground floor (errors, answers, yaml_section, records) and numpy (not
scipy: its two special functions are in special.py, without scipy's 0.2 s import). Never
profiles, protocol, exo/, log/, session/ or analysis/: the protocol composes the learning
settings, not the other way round.
"""
