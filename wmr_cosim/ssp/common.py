"""What reading and writing SSP 1.0 documents share: names, namespaces, value types, units, schema checks.

:mod:`.read` turns ``.ssd``/``.ssv`` documents and ``.ssp`` archives into a
:class:`~wmr_cosim.ssp.model.SystemStructure`; :mod:`.write` does the reverse.  Both
check every document against the official SSP 1.0 schemas with :func:`check_ssd` and
:func:`check_ssv`.
"""

from pathlib import PurePosixPath
from urllib.parse import unquote, urlsplit

from ..core.errors import UserError
from . import schema
from .model import MASTER_NAMESPACE

__all__ = [
    "SSD_NAME",
    "FMU_TYPE",
    "PARAMETER_SET_TYPE",
    "SSP_VERSION",
    "NAMESPACES",
    "MASTER_TAG",
    "BASE_UNITS",
    "UNIT_SCALING",
    "VALUE_TYPES",
    "tag",
    "relative_path",
    "check_ssd",
    "check_ssv",
]

SSD_NAME = "SystemStructure.ssd"  # the default SSD of an SSP archive
FMU_TYPE = "application/x-fmu-sharedlibrary"
PARAMETER_SET_TYPE = "application/x-ssp-parameter-set"
SSP_VERSION = "1.0"
NAMESPACES = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
MASTER_TAG = f"{{{MASTER_NAMESPACE}}}Master"
# Exponents of ssc:BaseUnit, in the schema's order, then its factor and offset.
BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
UNIT_SCALING = {"factor": 1.0, "offset": 0.0}
# Value types the orchestrator passes to FMUs, and how their xs: lexical forms read.
VALUE_TYPES = {
    "Real": float,
    "Integer": int,
    "Boolean": lambda text: text.strip() in ("true", "1"),
    "String": str,
}


def tag(prefix, name):
    """The qualified name of element ``name`` in the namespace of ``prefix`` ('ssd', 'ssc' or 'ssv')."""
    return f"{{{NAMESPACES[prefix]}}}{name}"


def relative_path(source):
    """``source`` (a URI relative to the SSD) as a relative POSIX path, or None if it leaves the SSD's folder."""
    parts = urlsplit(source)
    if parts.scheme or parts.netloc or parts.query or parts.fragment:
        return None
    path = PurePosixPath(unquote(parts.path).replace("\\", "/"))
    if not path.parts or path.is_absolute() or ".." in path.parts or ":" in path.parts[0]:
        return None
    return path


def check_ssv(root, where, error=UserError):
    """Check an SSV document against the SSV schema."""
    schema.check(root, schema.SSV_SCHEMA, where, error)


def check_ssd(root, where, error=UserError):
    """Check an SSD against the SSD schema, and its inline parameter sets against the SSV schema."""
    schema.check(root, schema.SSD_SCHEMA, where, error)
    for parameter_set in root.iterfind("ssd:System//ssd:ParameterValues/ssv:ParameterSet", NAMESPACES):
        check_ssv(parameter_set, where, error)

