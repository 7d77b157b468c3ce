"""What an ELF shared library asks of the machine that loads it, read from the file without running it.

:func:`needed` gives its ``DT_NEEDED`` entries (the libraries it links) and :func:`glibc_versions`
the ``GLIBC_x.y`` versions of the symbols it takes from the C library (its ``.gnu.version_r``
section), so that an FMU can say the oldest glibc its binaries load on.  ELF64 little-endian
(x86-64) only; anything else is :class:`ValueError`.

Standard library only: ``wmr-cosim validate`` reads FMUs with it on machines without binutils.
"""

import re
import struct

__all__ = ["cut_short", "needed", "glibc_versions", "oldest_glibc"]

_SHT_DYNAMIC, _SHT_GNU_VERNEED = 6, 0x6FFFFFFE
_DT_NEEDED = 1


def _sections(data):
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise ValueError("not an ELF64 little-endian file")
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, _ = struct.unpack_from("<HHH", data, 0x3A)
    sections = []
    for i in range(shnum):
        name, kind, _, _, offset, size, link, _, _, _ = struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize)
        sections.append((kind, offset, size, link))
    return sections


def _string(data, table, index):
    start = table[1] + index
    return data[start:data.index(b"\0", start)].decode("ascii", "replace")


def cut_short(data):
    """Why the ELF file ``data`` is not whole (a str), or None: a file cut short maps pages past its end,
    and touching them is a SIGBUS of the process that loads it, not an error it can report."""
    if len(data) < 64 or data[:4] != b"\x7fELF":
        return f"{len(data)} bytes, not an ELF file"
    if data[4] != 2 or data[5] != 1:
        return "not an ELF64 little-endian file"
    phoff, = struct.unpack_from("<Q", data, 0x20)
    shoff, = struct.unpack_from("<Q", data, 0x28)
    phentsize, phnum = struct.unpack_from("<HH", data, 0x36)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x3A)
    if phoff + phnum * phentsize > len(data):
        return f"{len(data)} bytes, its program headers end at byte {phoff + phnum * phentsize}"
    end = max([shoff + shnum * shentsize] + [
        offset + size for kind, offset, size in
        (struct.unpack_from("<I4xQ16xQ", data, phoff + i * phentsize) for i in range(phnum)) if kind == 1])
    if end > len(data):
        return f"{len(data)} bytes where its segments and section headers need {end}"
    return None


def needed(data):
    """The ``DT_NEEDED`` names of the ELF file whose bytes are ``data``, in order."""
    sections = _sections(data)
    names = []
    for kind, offset, size, link in sections:
        if kind != _SHT_DYNAMIC:
            continue
        for at in range(offset, offset + size, 16):
            tag, value = struct.unpack_from("<qQ", data, at)
            if tag == 0:
                break
            if tag == _DT_NEEDED:
                names.append(_string(data, sections[link], value))
    return names


def glibc_versions(data):
    """The ``GLIBC_x.y`` versions the ELF file ``data`` requires, as ``(x, y)`` tuples, sorted."""
    sections = _sections(data)
    found = set()
    for kind, offset, _, link in sections:
        if kind != _SHT_GNU_VERNEED:
            continue
        strings = sections[link]
        at = offset
        while True:
            _, count, _, aux, following = struct.unpack_from("<HHIII", data, at)
            entry = at + aux
            for _ in range(count):
                _, _, _, name, next_aux = struct.unpack_from("<IHHII", data, entry)
                match = re.fullmatch(r"GLIBC_(\d+)\.(\d+)(?:\.\d+)?", _string(data, strings, name))
                if match:
                    found.add((int(match[1]), int(match[2])))
                if not next_aux:
                    break
                entry += next_aux
            if not following:
                break
            at += following
    return sorted(found)


def oldest_glibc(files):
    """The oldest glibc on which all of ``files`` (bytes of ELF files) load: ``"2.34"``, or None if none asks."""
    versions = [v for data in files for v in glibc_versions(data)]
    return "{}.{}".format(*max(versions)) if versions else None
