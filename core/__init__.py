"""roomgraph's domain: geometry, worlds, sonar, the Hough rectangle fit, the hybrid map.

Pure Python and numpy (numba for the hot loops). Nothing here imports FastAPI, pydantic or viser.
"""
