"""The preference-learning core: numpy and scipy only, no I/O."""
