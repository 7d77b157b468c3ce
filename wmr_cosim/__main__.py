"""``python -m wmr_cosim`` is the ``wmr-cosim`` command."""

import sys

from .cli import main

sys.exit(main())
