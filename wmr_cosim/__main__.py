"""``python -m wmr_cosim`` is the ``wmr-cosim`` command."""

from .cli import console

console()
