"""Numbers as a user writes them on the command line: plain decimal numerals only.

Python's ``float`` and ``int`` also read ``0_02``, ``١٢`` (Arabic-Indic digits), ``infinity``
and surrounding blanks; a user never means those, so they are refused here.
"""

import math
import re

__all__ = ["INT32", "parse_real", "parse_integer", "finite_number", "count"]

INT32 = (-2**31, 2**31 - 1)  # the range of fmi2Integer
_REAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_INTEGER = re.compile(r"[+-]?[0-9]+")


def parse_real(text):
    """The finite float that ``text`` writes as a decimal numeral; ValueError otherwise."""
    if not _REAL.fullmatch(text):
        raise ValueError(text)
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(text)
    return value


def parse_integer(text, low=INT32[0], high=INT32[1]):
    """The integer ``text`` writes in decimal, within ``low..high``; ValueError otherwise."""
    if not _INTEGER.fullmatch(text):
        raise ValueError(text)
    value = int(text, 10)
    if not low <= value <= high:
        raise ValueError(text)
    return value


def finite_number(text):
    """An argparse ``type``: a finite decimal numeral."""
    import argparse

    try:
        return parse_real(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a finite number") from None


def count(text):
    """An argparse ``type``: a decimal integer in the 32-bit range."""
    import argparse

    try:
        return parse_integer(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not an integer in {INT32[0]}..{INT32[1]}") from None
