"""The HTTP layer: thin FastAPI routes over :mod:`artprof_server.services`."""
