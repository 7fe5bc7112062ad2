"""The preference-learning core: belief, likelihood, acquisitions, the Learner, its settings.

No I/O. May import: the ground floor (errors, answers, yaml_section, records), numpy and
scipy (scipy.special's expit and logsumexp). Never
profiles, protocol, exo/, log/, session/ or analysis/: the protocol composes the learning
settings, not the other way round.
"""
