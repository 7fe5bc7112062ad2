"""prefex hardware-backend example (see backend.py); sdk.py stands in for a motor SDK."""
