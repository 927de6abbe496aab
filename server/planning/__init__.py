"""Dynamic task planning (§5 of the paper).

* :mod:`~artprof_server.planning.algorithm` — Algorithm 1 as a pure, resumable core.
"""
