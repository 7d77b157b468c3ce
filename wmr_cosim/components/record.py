"""What the builder records inside each FMU: ``resources/wmr_cosim_build.json``.

A JSON object with ``fingerprint`` (of the sources the FMU was built from, see
:mod:`.build`) and ``guid``, the GUID its model description declared at build, which the
FMU's loader also holds.  Kept apart from :mod:`.build` so that hosts (the orchestrator)
read it without importing pythonfmu.
"""

import json
import zipfile
from pathlib import Path

__all__ = ["FINGERPRINT_MEMBER", "build_record"]

FINGERPRINT_MEMBER = "resources/wmr_cosim_build.json"


def build_record(fmu):
    """The build record of an FMU file or unpacked FMU folder as a dict, or None if it has none."""
    try:
        if Path(fmu).is_dir():
            data = (Path(fmu) / FINGERPRINT_MEMBER).read_bytes()
        else:
            with zipfile.ZipFile(fmu) as z:
                data = z.read(FINGERPRINT_MEMBER)
        record = json.loads(data)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None
    return record if isinstance(record, dict) else None
