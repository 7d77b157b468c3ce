"""Unpacking untrusted zip archives (SSP archives and FMUs), the one way it is done here.

An archive may come from anyone, so before a byte is written:

* the archive must be a regular file (a FIFO or a device would block or never end);
* every member name must stay inside the folder it is unpacked into (no absolute
  path, no ``..``, no drive letter), appear once, and be a regular file or a folder:
  symbolic links, FIFOs, devices and sockets are refused;
* only the members asked for are unpacked (the ones the system refers to), each at
  most :attr:`UnpackLimits.member` bytes, all of them together at most
  :attr:`UnpackLimits.total`, and none larger than 1 MiB expanding more than
  :attr:`UnpackLimits.ratio` times (a zip bomb).

The sizes are checked against the archive's directory first and again while the bytes
are copied (zipfile stops a member at its declared size and checks its CRC).  Every
refusal is a :class:`~wmr_cosim.core.errors.UserError` of one line naming the archive
and the member.
"""

import os
import re
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from .core.errors import UserError

__all__ = ["UnpackLimits", "DEFAULT_LIMITS", "ZipArchive", "safe_unpack", "parse_limits", "require_regular_file"]

_MiB = 2**20
_RATIO_FLOOR = _MiB  # members up to this size may compress arbitrarily well: they cannot hurt
_UNITS = {"": 1, "k": 2**10, "m": 2**20, "g": 2**30, "t": 2**40}
_CHUNK = _MiB


@dataclass(frozen=True)
class UnpackLimits:
    """Bounds on what unpacking one archive may write.

    Attributes
    ----------
    member : int
        Largest size of one unpacked member, in bytes.
    total : int
        Largest size of all members unpacked from one archive together, in bytes.
    ratio : float
        Largest ratio of unpacked to compressed size of a member larger than 1 MiB.
    members : int
        Largest number of members an archive may list.
    """

    member: int = 512 * _MiB
    total: int = 2048 * _MiB
    ratio: float = 200.0
    members: int = 10_000


DEFAULT_LIMITS = UnpackLimits()


def _size(text):
    match = re.fullmatch(r"\s*(\d+)\s*([kmgt]?)i?b?\s*", text, re.IGNORECASE)
    if not match:
        raise ValueError
    return int(match.group(1)) * _UNITS[match.group(2).lower()]


def parse_limits(text, base=DEFAULT_LIMITS):
    """Limits from ``"member=1G,total=4G,ratio=500,members=20000"`` (any subset; the rest from ``base``).

    Raises
    ------
    UserError
        If an item is not ``name=value`` with a known name and a positive value.
    """
    values = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, _, value = item.partition("=")
        name = name.strip()
        try:
            if name in ("member", "total"):
                number = _size(value)
            elif name == "members":
                number = int(value, 10)
            elif name == "ratio":
                number = float(value)
            else:
                raise UserError(f"--unpack-limits {text}: unknown limit '{name}' (known: member, total, ratio, "
                                "members)")
        except ValueError:
            raise UserError(f"--unpack-limits {text}: bad value '{value}' for {name}") from None
        if not 0 < number < float("inf"):
            raise UserError(f"--unpack-limits {text}: {name} must be > 0")
        values[name] = number
    return UnpackLimits(**{**base.__dict__, **values})


def _human(n):
    for unit in ("bytes", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024


def require_regular_file(path, what="file"):
    """Refuse ``path`` unless it is a regular file (following links); a FIFO would block the reader."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise UserError(f"{path}: no such file or folder") from None
    except OSError as e:
        raise UserError(f"{path}: cannot read the {what} ({e.strerror})") from None
    if not stat.S_ISREG(mode):
        raise UserError(f"{path}: not a regular file (a FIFO, a device or a socket); the {what} must be a file")


def _check_name(archive, name):
    path = PurePosixPath(name.replace("\\", "/"))
    if path.is_absolute() or ".." in path.parts or (path.parts and ":" in path.parts[0]) or "\0" in name:
        raise UserError(f"{archive}: member {name!r} has an absolute path or a '..' component; "
                        "refusing to unpack the archive")


def _check_type(archive, info):
    if info.create_system != 3:  # only Unix archives carry a file type
        return
    kind = stat.S_IFMT(info.external_attr >> 16)
    if kind not in (0, stat.S_IFREG, stat.S_IFDIR):
        what = ("a symbolic link" if kind == stat.S_IFLNK else "a FIFO" if kind == stat.S_IFIFO
                else "a device" if kind in (stat.S_IFCHR, stat.S_IFBLK) else "a special file")
        raise UserError(f"{archive}: member {info.filename!r} is {what}; refusing to unpack the archive")


def checked_members(archive, label, limits=None):
    """The members of the open zip ``archive`` by name, checked by the rules of unpacking (the module
    docstring): at most ``limits.members`` of them, no absolute or '..' path, no link, FIFO or device, no name
    twice.  Raises UserError naming ``label`` and the member."""
    limits = limits or DEFAULT_LIMITS
    infos = archive.infolist()
    if len(infos) > limits.members:
        raise UserError(f"{label}: {len(infos)} members, more than the limit of {limits.members}")
    members = {}
    for info in infos:
        _check_name(label, info.filename)
        _check_type(label, info)
        name = info.filename.rstrip("/")
        if name in members:
            raise UserError(f"{label}: member {info.filename!r} appears twice; refusing the archive")
        members[name] = info
    return members


class ZipArchive:
    """An untrusted zip archive opened for unpacking selected members (see the module docstring).

    Parameters
    ----------
    path : path
        The archive.
    label : str, optional
        How messages name the archive (default: ``path``).
    limits : UnpackLimits, optional
    kind : str
        What the archive is, for messages: "not an <kind>" ("SSP archive", "FMU").

    Use as a context manager; :meth:`extract` unpacks one member, counting towards the total.
    """

    def __init__(self, path, label=None, limits=None, kind="archive"):
        self.label = str(path) if label is None else label
        self.limits = limits or DEFAULT_LIMITS
        self.written = 0
        require_regular_file(path, kind)
        if not zipfile.is_zipfile(path):
            raise UserError(f"{self.label}: not an {kind} (not a zip file)")
        try:
            self._zip = zipfile.ZipFile(path)
        except (zipfile.BadZipFile, zipfile.LargeZipFile, NotImplementedError, RuntimeError, EOFError, ValueError) as e:
            raise UserError(f"{self.label}: damaged or unsupported zip archive ({e})") from None
        try:
            self.members = checked_members(self._zip, self.label, self.limits)
        except BaseException:
            self._zip.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        self._zip.close()

    def files(self):
        """Names of the file members (not folders), in archive order."""
        return [name for name, info in self.members.items() if not info.is_dir()]

    def is_file(self, name):
        info = self.members.get(name)
        return info is not None and not info.is_dir()

    def _check_size(self, info):
        name, limits = info.filename, self.limits
        if info.file_size > limits.member:
            raise UserError(f"{self.label}: member {name!r} unpacks to {_human(info.file_size)}, more than the "
                            f"limit of {_human(limits.member)} per member (--unpack-limits member=...)")
        if info.file_size > _RATIO_FLOOR and info.file_size > limits.ratio * max(1, info.compress_size):
            raise UserError(f"{self.label}: member {name!r} expands {info.file_size / max(1, info.compress_size):.0f} "
                            f"times, more than the limit of {limits.ratio:g} (a zip bomb?; --unpack-limits ratio=...)")
        if self.written + info.file_size > limits.total:
            raise UserError(f"{self.label}: unpacking member {name!r} would write more than the limit of "
                            f"{_human(limits.total)} per archive (--unpack-limits total=...)")

    def check(self, name):
        """Refuse the file member ``name`` as :meth:`extract` would, without unpacking it (it was, before)."""
        self._check_size(self.members[name])

    def extract(self, name, folder):
        """Unpack the file member ``name`` into ``folder`` (its path below it kept); return the file's path."""
        info = self.members[name]
        self._check_size(info)
        target = Path(folder, *PurePosixPath(name.replace("\\", "/")).parts)
        target.parent.mkdir(parents=True, exist_ok=True)
        budget = min(info.file_size, self.limits.member, self.limits.total - self.written)
        copied = 0
        try:
            with self._zip.open(info) as source, open(target, "wb") as sink:
                while chunk := source.read(_CHUNK):
                    copied += len(chunk)
                    if copied > budget:  # only if the directory lied and zipfile did not notice
                        raise UserError(f"{self.label}: member {name!r} is larger than its archive says")
                    sink.write(chunk)
        except (zipfile.BadZipFile, NotImplementedError, RuntimeError, EOFError, ValueError, OSError) as e:
            target.unlink(missing_ok=True)
            reason = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
            raise UserError(f"{self.label}: cannot unpack member {name!r} ({reason})") from None
        except BaseException:
            target.unlink(missing_ok=True)
            raise
        self.written += copied
        return target


def safe_unpack(path, folder, include=None, label=None, limits=None, kind="archive"):
    """Unpack the file members of the zip archive ``path`` that ``include(name)`` accepts into ``folder``.

    All of them when ``include`` is None.  Checks and limits as in the module docstring.

    Returns
    -------
    list of str
        The names of the members unpacked.
    """
    with ZipArchive(path, label, limits, kind) as archive:
        names = [n for n in archive.files() if include is None or include(n)]
        for name in names:
            archive.extract(name, folder)
    return names
