"""The HTTP routes, one router per resource; each validates, calls a service, returns a schema."""
