"""The user's cache: what one process prepares for the later ones (unpacked FMUs, the compiled loop).

``$WMR_COSIM_CACHE``, else ``$XDG_CACHE_HOME/wmr-cosim``, else ``~/.cache/wmr-cosim``.  Every
entry is named by the digest of what it was made from and written whole under a temporary
name, then renamed, so processes side by side share it safely; removing the folder at any
time only costs the next run the time to make its entries again.
"""

import os
import shutil
import time
from pathlib import Path

__all__ = ["cache_dir", "prune"]


def cache_dir(*parts):
    """The cache folder (or a path inside it); not created here."""
    explicit = os.environ.get("WMR_COSIM_CACHE")
    if explicit:
        root = Path(explicit)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = Path(base) / "wmr-cosim"
    # absolute: hosts are given file URIs of the FMUs unpacked there, which a relative path cannot be
    return Path(os.path.abspath(root)).joinpath(*parts)


def prune(folder, keep_days=30.0):
    """Remove the entries of ``folder`` not used (modified) for ``keep_days``; errors are ignored."""
    limit = time.time() - keep_days * 86400.0
    try:
        entries = list(Path(folder).iterdir())
    except OSError:
        return
    for entry in entries:
        try:
            if entry.name.startswith(".") or entry.stat().st_mtime >= limit:
                continue
            if entry.is_dir():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink()
        except OSError:
            pass
