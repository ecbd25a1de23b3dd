"""frictionride's benchmark harness, one module per section (``python benchmarks/run.py``)."""
