"""Subcommands of ``wmr-cosim``: build."""


def add_commands(subparsers):
    pass
