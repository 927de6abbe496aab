"""The ontology files and rule files that ship with ARTProF, as package data.

``DIRECTORY`` is where they lie (the repository's ``ontology/`` folder in an editable
install, the installed package folder otherwise). See ``README.md`` beside this file for
the vocabulary.
"""

from pathlib import Path

DIRECTORY: Path = Path(__file__).resolve().parent
RULES_DIRECTORY: Path = DIRECTORY / "rules"

__all__ = ["DIRECTORY", "RULES_DIRECTORY"]
