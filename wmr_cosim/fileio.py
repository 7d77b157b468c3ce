"""Writing result files so that nothing is ever left half-written, alone or as a set.

Every file is written to a temporary name in the same folder and renamed over the
final name only once complete (``os.replace`` is atomic on POSIX and Windows), so an
interrupted or failed run leaves the previous file, or none, but never a partial one.

Files that belong together (``results.csv``, the figures and ``summary.json`` of one run)
are written as a :func:`file_set`: each goes to its temporary name, and only when all are
complete are they renamed, one after the other in the order written, with SIGINT, SIGTERM
and SIGHUP held until the last rename is done.  A signal or an error before that leaves
every earlier file as it was; a signal during the renames takes effect right after them.
"""

import contextlib
import contextvars
import glob
import hashlib
import json
import os
import signal
import tempfile
import threading
import time
from pathlib import Path

__all__ = ["atomic_write", "write_json", "ensure_output_dir", "file_set", "FileSet", "file_digest"]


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
    files of ``path`` that killed writers left behind are removed first.  Inside a
    :func:`file_set` of the folder of ``path`` the rename waits for the whole set.
    """
    path = Path(path)
    batch = _FILE_SET.get()
    staged = batch is not None and batch.holds(path)
    _remove_stale_parts(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".part", dir=path.parent)
    try:
        with os.fdopen(fd, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _file_mode())
        if staged:
            batch.stage(path, tmp)
        else:
            os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


_FILE_SET = contextvars.ContextVar("wmr_cosim_file_set", default=None)
_HELD_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


def file_digest(path):
    """``{"bytes": size, "sha256": hex digest}`` of the file ``path``."""
    h = hashlib.sha256()
    size = 0
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
            size += len(block)
    return {"bytes": size, "sha256": h.hexdigest()}


class FileSet:
    """The files of one :func:`file_set`: written to temporary names, renamed together at its end."""

    def __init__(self, directory, checkpoint=None):
        self.directory = Path(directory).resolve()
        self.checkpoint = checkpoint
        self._staged = {}  # final path -> temporary path, in the order written

    def holds(self, path):
        """Whether ``path`` is in the set's folder (its writes wait for the set)."""
        return Path(path).parent.resolve() == self.directory

    def stage(self, path, tmp):
        """Note the complete temporary file ``tmp`` of ``path``; a second write of ``path`` replaces the first."""
        earlier = self._staged.pop(Path(path), None)
        if earlier is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(earlier)
        self._staged[Path(path)] = tmp
        if self.checkpoint is not None:
            self.checkpoint()

    def digests(self):
        """Size and SHA-256 of every file written so far, by name: what a reader checks the set with."""
        return {path.name: file_digest(tmp) for path, tmp in self._staged.items()}

    def discard(self):
        for tmp in self._staged.values():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        self._staged.clear()

    def commit(self, remove):
        """Remove the files ``remove``, then rename the staged files in the order written."""
        with _signals_held():
            try:
                for name in remove:
                    (self.directory / name).unlink(missing_ok=True)
                for path, tmp in list(self._staged.items()):
                    os.replace(tmp, path)
                    del self._staged[path]
            finally:
                self.discard()  # what an error left unrenamed
            _sync_directory(self.directory)


def _sync_directory(directory):
    """Make the renames durable (POSIX; elsewhere, and on file systems that refuse, nothing)."""
    with contextlib.suppress(OSError, AttributeError):
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def _signals_held():
    """SIGINT, SIGTERM and SIGHUP wait until the block is done, then reach the handler that was in place.

    Only the main thread receives signals in Python; in another thread this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending = []
    previous = {}
    try:
        for signum in _HELD_SIGNALS:
            previous[signum] = signal.signal(signum, lambda signum, frame: pending.append(signum))
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)
        if pending:
            signal.raise_signal(pending[0])


@contextlib.contextmanager
def file_set(directory, remove=(), checkpoint=None):
    """Write the files of ``directory`` that :func:`atomic_write` writes in this block as one set.

    Each file goes to its temporary name; when the block ends normally the files named in
    ``remove`` are deleted (reports the new set makes stale), then the files written are
    renamed over their names in the order they were written, with signals held (a signal
    that comes meanwhile takes effect after the last rename).  An exception in the block
    (a signal included) removes the temporary files and leaves the folder as it was.
    Writing the set's record last (``summary.json`` with :meth:`FileSet.digests` of the
    others) lets a reader check that the files it sees belong together.

    ``checkpoint``, if given, is called after each file is complete: a place to raise on a
    stop request noted meanwhile (a signal deferred while a library, matplotlib say, draws).

    Yields
    ------
    FileSet
    """
    batch = FileSet(directory, checkpoint)
    token = _FILE_SET.set(batch)
    try:
        yield batch
    except BaseException:
        _FILE_SET.reset(token)
        batch.discard()
        raise
    _FILE_SET.reset(token)
    batch.commit(remove)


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
