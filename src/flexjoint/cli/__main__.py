"""``python -m flexjoint.cli``: the ``flexjoint`` command."""

import sys

from .main import main

sys.exit(main())
