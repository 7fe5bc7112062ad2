"""The preference-learning core: belief, likelihood, acquisitions, the Learner, its settings.

No I/O. May import: the ground floor (errors, answers, yaml_section, and of records/ only the
feature names of records/features.py: the session builds the file's records from the
learner's LearnerSnapshot), numpy and scipy (scipy.special's expit and logsumexp). Never
profiles, protocol, exo/, log/, session/ or analysis/: the protocol composes the learning
settings, not the other way round.
"""
