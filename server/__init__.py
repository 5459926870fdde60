"""roomgraph's HTTP service: a FastAPI adapter over :mod:`core`."""

from importlib import metadata

try:
    __version__ = metadata.version("roomgraph")
except metadata.PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"
