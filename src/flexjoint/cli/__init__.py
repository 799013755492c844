"""The ``flexjoint`` command line: one module per subcommand, a thin layer over the public API.

No computation lives here: each subcommand parses its arguments, calls the API and prints.
"""

from .main import main

__all__ = ["main"]
