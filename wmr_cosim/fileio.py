"""Writing result files so that nothing is ever left half-written.

Every file is written to a temporary name in the same folder and renamed over the
final name only once complete (``os.replace`` is atomic on POSIX and Windows), so an
interrupted or failed run leaves the previous file, or none, but never a partial one.
"""

import contextlib
import glob
import json
import os
import tempfile
import time
from pathlib import Path

__all__ = ["atomic_write", "write_json", "ensure_output_dir"]


def _file_mode():
    """The permissions a newly created file gets under the current umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


_STALE_AGE_S = 24 * 3600  # a temporary file that names no process is stale after a day


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # it exists, but is another user's
        return True
    return True


def _remove_stale_parts(path):
    """Remove the temporary files of ``path`` left by writers that were killed (SIGKILL, power loss).

    A temporary file is named ``.<name>.<pid>.<random>.part``: it is stale once no process has
    that id.  One naming no process (written by an older version) is stale after a day.  Files
    of live writers, another process writing the same folder, are left alone.
    """
    now = time.time()
    for part in path.parent.glob(f".{glob.escape(path.name)}.*.part"):
        middle = part.name[len(path.name) + 2:-len(".part")]
        pid = middle.partition(".")[0]
        try:
            stale = not _alive(int(pid)) if pid.isdigit() and "." in middle else \
                now - part.stat().st_mtime > _STALE_AGE_S
            if stale:
                part.unlink()
        except OSError:  # gone meanwhile, or not ours to remove
            pass


@contextlib.contextmanager
def atomic_write(path, mode="w", **kwargs):
    """Open a temporary file next to ``path``; on success rename it to ``path``.

    On an exception the temporary file is removed and ``path`` is untouched.  The file
    gets the permissions of any new file (mkstemp's private 0600 is not kept).  Temporary
    files of ``path`` that killed writers left behind are removed first.
    """
    path = Path(path)
    _remove_stale_parts(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _file_mode())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_json(path, data):
    """Write ``data`` as indented JSON, atomically."""
    with atomic_write(path, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2, sort_keys=False)
        f.write("\n")


def ensure_output_dir(path, files=()):
    """Create the output folder ``path`` (and parents) and make sure it can take ``files``.

    Checked before anything runs, so that a long run is not lost at its end: the folder can
    be created, a file can be written in it (under a name as long as the temporary names of
    :func:`atomic_write`), and none of ``files`` exists as anything but a regular file.

    Raises
    ------
    UserError
        Naming the folder (or the file) and why.
    """
    from .core.errors import UserError

    if str(path) == "":
        raise UserError("--out: the output folder name is empty")
    path = Path(path)
    try:
        if path.exists() and not path.is_dir():
            raise UserError(f"--out {path}: exists and is not a folder")
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--out {path}: cannot create the folder ({e.strerror})") from None
    for name in files:
        target = path / name
        if (target.exists() or target.is_symlink()) and not target.is_file():
            raise UserError(f"--out {path}: {name} exists and is not a regular file, so it cannot be replaced")
    longest = max(files, key=len, default="results.partial.csv")
    try:
        fd, probe = tempfile.mkstemp(prefix=f".{longest}.{os.getpid()}.", suffix=".part", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise UserError(f"--out {path}: cannot write files in the folder ({e.strerror})") from None
    return path
