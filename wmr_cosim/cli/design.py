"""Subcommands of ``wmr-cosim``: design."""


def add_commands(subparsers):
    pass
