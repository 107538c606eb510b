"""Core (numpy/scipy/numba) tests; shared helper: reference.py."""
