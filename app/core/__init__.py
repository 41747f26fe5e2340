"""The algorithms: pure functions on numpy/scipy arrays and dataclasses.

Nothing here imports FastAPI, SQLAlchemy, dramatiq or ``schemas``; the CLI, the workers and the
benchmarks all call these functions (``tests/test_boundaries.py`` enforces it).
"""
