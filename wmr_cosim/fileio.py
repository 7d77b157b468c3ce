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


def ensure_output_dir(path):
    """Create the output folder ``path`` (and parents); raise UserError if that is impossible."""
    from .core.errors import UserError

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserError(f"--out {path}: exists and is not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--out {path}: cannot create the folder ({e.strerror})") from None
    return path
