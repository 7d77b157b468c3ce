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

Writing (:func:`ssd_bytes`, :func:`ssv_bytes`; :func:`wmr_cosim.ssp.ssd.write_ssp` with
``version="2.0"``) makes SSP 1.0's documents with :mod:`.ssd`'s writer and turns them into
SSP 2.0 ones, then checks them against the SSP 2.0 schemas.  Reading is :mod:`.ssd`'s reader:
it checks a document against the schemas of the version it declares and reads ``Float64`` as
a Real and ``Int32`` as an Integer (:data:`~.model.SSP2_TYPES`), so the model of an SSP 2.0
system is the same as that of an SSP 1.0 one, with ``version`` "2.0".
"""

from lxml import etree

from . import ssd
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
    for element in [root, *root.iter(ssd._tag("ssv", "ParameterSet"))]:
        if element.get("version") is not None:
            element.set("version", VERSION)
    for parent_prefix, parent_name, prefix in _TYPED:
        for parent in root.iter(ssd._tag(parent_prefix, parent_name)):
            for typed in parent.iterchildren(etree.Element):
                name = etree.QName(typed).localname
                if typed.tag == ssd._tag(prefix, name) and name in TYPE_NAMES:
                    typed.tag = ssd._tag(prefix, TYPE_NAMES[name])
    return root


def _converted(data, what, check):
    root = to_ssp2(etree.fromstring(data))
    return ssd._serialized(root, what, check)


def ssd_bytes(structure):
    """The ``SystemStructure.ssd`` of ``structure`` as SSP 2.0 (see :func:`wmr_cosim.ssp.ssd.ssd_bytes`)."""
    return _converted(ssd.ssd_bytes(structure), f"{ssd.SSD_NAME} (SSP 2.0)", ssd._check_ssd)


def ssv_bytes(name, entries, units=None):
    """An ``.ssv`` document as SSP 2.0 (see :func:`wmr_cosim.ssp.ssd.ssv_bytes`)."""
    return _converted(ssd.ssv_bytes(name, entries, units), f"parameter set {name!r} (SSP 2.0)", ssd._check_ssv)


def writers(version):
    """``(ssd_bytes, ssv_bytes)`` of SSP ``version`` ("1.0" or "2.0")."""
    if version == VERSION:
        return ssd_bytes, ssv_bytes
    if version == ssd.SSP_VERSION:
        return ssd.ssd_bytes, ssd.ssv_bytes
    raise ValueError(f"SSP version {version!r}: only {ssd.SSP_VERSION} and {VERSION} are written")
