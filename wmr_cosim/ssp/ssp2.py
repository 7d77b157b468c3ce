"""SSP 2.0 next to SSP 1.0: what an SSP 2.0 document says differently, for writing and reading.

SSP 2.0 (Modelica Association Project SSP, 2.0) is the system description for FMI 3.0.  It
keeps SSP 1.0's namespaces (``http://ssp-standard.org/SSP1/...``) and, for everything the
systems of this package use (components, typed connectors, parameter bindings by ``source``
or inline, connections, units, the default experiment and its annotations), SSP 1.0's
elements.  What differs:

* the ``version`` attribute of the SSD and of every parameter set is ``2.0``;
* connector and parameter types are named as FMI 3.0 names them: a Real is ``Float64``, an
  Integer ``Int32`` (:data:`TYPE_NAMES`);
* the documents are checked against the SSP 2.0 schemas (:mod:`.schema` picks them by the
  ``version`` attribute).

Writing (:func:`ssd_bytes`, :func:`ssv_bytes`; :func:`wmr_cosim.ssp.write.write_ssp` with
``version="2.0"``) makes SSP 1.0's documents with :mod:`.write` and turns them into SSP 2.0
ones, then checks them against the SSP 2.0 schemas.  Reading is :mod:`.read`:
it checks a document against the schemas of the version it declares and reads ``Float64`` as
a Real and ``Int32`` as an Integer (:data:`~.model.SSP2_TYPES`), so the model of an SSP 2.0
system is the same as that of an SSP 1.0 one, with ``version`` "2.0".
"""

from lxml import etree

from . import write
from .common import SSD_NAME, SSP_VERSION, check_ssd, check_ssv, tag
from .model import SSP2_TYPES
from .schema import SSP2

__all__ = ["VERSION", "TYPE_NAMES", "ssd_bytes", "ssv_bytes", "writers", "to_ssp2"]

VERSION = SSP2
# The model's (SSP 1.0's) type names -> SSP 2.0's, as FMI 3.0 names them
TYPE_NAMES = {kind: name for name, kind in SSP2_TYPES.items()}
# Where a type is named: under a connector (ssc:) and under a parameter (ssv:)
_TYPED = (("ssd", "Connector", "ssc"), ("ssv", "Parameter", "ssv"))


def to_ssp2(root):
    """Turn the SSP 1.0 document ``root`` (an SSD or an SSV, element tree in place) into SSP 2.0."""
    for element in [root, *root.iter(tag("ssv", "ParameterSet"))]:
        if element.get("version") is not None:
            element.set("version", VERSION)
    for parent_prefix, parent_name, prefix in _TYPED:
        for parent in root.iter(tag(parent_prefix, parent_name)):
            for typed in parent.iterchildren(etree.Element):
                name = etree.QName(typed).localname
                if typed.tag == tag(prefix, name) and name in TYPE_NAMES:
                    typed.tag = tag(prefix, TYPE_NAMES[name])
    return root


def _converted(data, what, check):
    root = to_ssp2(etree.fromstring(data))
    return write._serialized(root, what, check)


def ssd_bytes(structure):
    """The ``SystemStructure.ssd`` of ``structure`` as SSP 2.0 (see :func:`wmr_cosim.ssp.write.ssd_bytes`)."""
    return _converted(write.ssd_bytes(structure), f"{SSD_NAME} (SSP 2.0)", check_ssd)


def ssv_bytes(name, entries, units=None):
    """An ``.ssv`` document as SSP 2.0 (see :func:`wmr_cosim.ssp.write.ssv_bytes`)."""
    return _converted(write.ssv_bytes(name, entries, units), f"parameter set {name!r} (SSP 2.0)", check_ssv)


def writers(version):
    """``(ssd_bytes, ssv_bytes)`` of SSP ``version`` ("1.0" or "2.0")."""
    if version == VERSION:
        return ssd_bytes, ssv_bytes
    if version == SSP_VERSION:
        return write.ssd_bytes, write.ssv_bytes
    raise ValueError(f"SSP version {version!r}: only {SSP_VERSION} and {VERSION} are written")
