"""Subcommands of ``wmr-cosim``: run."""


def add_commands(subparsers):
    pass
