"""prefex host plug-in example (see plugin.py); sdk.py stands in for a vendor's SDK."""
