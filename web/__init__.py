"""roomgraph's 3-D viewer: a viser adapter over the service's session events."""
