"""ARTProF knowledge server: an OWL knowledge base with Prolog-syntax queries.

The domain core (``kb``, ``query``, and the reasoning packages) knows nothing of HTTP;
``api`` is the thin FastAPI layer over it.
"""

__version__ = "0.1.0"
