"""prefex: rapid online learning of hip exoskeleton assistance preferences."""

__version__ = "0.1.0"
