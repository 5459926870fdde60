"""roomgraph's HTTP service: a FastAPI adapter over :mod:`core`."""
