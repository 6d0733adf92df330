"""``python -m autophoto.cli``: the ``autophoto`` command."""

import sys

from . import main

sys.exit(main())
