"""Parsing SSP documents safely and checking them against the official SSP 1.0 and SSP 2.0 XML schemas.

The schemas are the normative XSD files of the Modelica Association Project SSP: for SSP 1.0
as fmpy ships them (``fmpy/ssp/schema``), for SSP 2.0 the copy kept in ``ssp/schema2``
(its README says where it comes from); each is compiled once per thread.  SSP 2.0 keeps
SSP 1.0's namespaces: a document is checked against the schemas of the version its root
says (``version="2.0"``: SSP 2.0; anything else: SSP 1.0, whose schema refuses any
version but 1.0).  Every
problem is reported as a :class:`~wmr_cosim.core.errors.UserError` of one line that
names the document, the line and what is wrong, e.g.
``paper.ssp: SystemStructure.ssd line 12: Element '{...}Foo': This element is not expected.``

Note that SSD 1.0 admits any content (``processContents="lax"``) inside annotations and
inside ``ssd:ParameterValues``, so an inline ``ssv:ParameterSet`` must be checked
separately against the SSV schema: :func:`check` accepts an element as well as a
whole document, and keeps the line numbers of the enclosing document.
"""

import os
import threading

from lxml import etree

from ..core.errors import UserError

__all__ = [
    "SSD_SCHEMA",
    "SSV_SCHEMA",
    "LOCK",
    "schema_dir",
    "schema",
    "errors",
    "check",
    "parse",
]

#: Held while an XML Schema is compiled or validates: libxml2's schema compiler is not safe to run
#: in two threads at once, and a validator keeps its errors in itself (fmpy's model description
#: reader compiles the FMI schema on every call: hold this around it too).
LOCK = threading.RLock()

SSD_SCHEMA = "SystemStructureDescription.xsd"
SSV_SCHEMA = "SystemStructureParameterValues.xsd"
SSP2 = "2.0"  # the version attribute of an SSP 2.0 document


def schema_dir(version="1.0"):
    """The folder holding the XSD files of SSP ``version``: 1.0's shipped with fmpy, 2.0's kept here."""
    if version == SSP2:
        return os.path.join(os.path.dirname(os.path.abspath(__file__)), "schema2")
    import fmpy.ssp

    return os.path.join(os.path.dirname(fmpy.ssp.__file__), "schema")


_COMPILED = threading.local()


def schema(name, version="1.0"):
    """The compiled :class:`lxml.etree.XMLSchema` of ``name`` (:data:`SSD_SCHEMA` or :data:`SSV_SCHEMA`) of SSP ``version``.

    Compiled on first use in each thread and kept for the life of the thread: lxml gives every
    thread its own libxml2 name dictionary, and a schema compiled in one thread that validates
    documents of another corrupts the heap (the process aborts at exit).
    """
    compiled = _COMPILED.__dict__.setdefault("schemas", {})
    key = (name, SSP2 if version == SSP2 else "1.0")
    if key not in compiled:
        compiled[key] = etree.XMLSchema(etree.parse(os.path.join(schema_dir(key[1]), name)))
    return compiled[key]


def version_of(document):
    """The ``version`` attribute of ``document``'s root (an element or element tree), or None."""
    root = document.getroot() if hasattr(document, "getroot") else document
    return root.get("version")


def errors(document, name):
    """The schema violations of ``document`` (an element or element tree) against schema ``name`` of the
    SSP version the document declares (:func:`version_of`).

    Returns
    -------
    list of (int, str)
        ``(line, message)`` of each violation, in document order; empty when valid.
    """
    with LOCK:
        validator = schema(name, version_of(document))
        if validator.validate(document):
            return []
        return [(entry.line, " ".join(entry.message.split())) for entry in validator.error_log]


def check(document, name, where, error=UserError):
    """Raise ``error`` (:class:`UserError` by default) unless ``document`` is valid against schema ``name``.

    Parameters
    ----------
    document : lxml.etree._Element or lxml.etree._ElementTree
        The document, or one element of it (checked as if it were the root).
    name : str
        :data:`SSD_SCHEMA` or :data:`SSV_SCHEMA`.
    where : str
        How the message names the document, e.g. ``"paper.ssp: SystemStructure.ssd"``.
    error : type, optional
        The exception class to raise; a writer checking its own output passes ValueError.

    Raises
    ------
    UserError
        With the first violation (line and message) and the number of further ones.
    """
    found = errors(document, name)
    if found:
        line, message = found[0]
        more = len(found) - 1
        tail = f" (and {more} further error{'s' if more > 1 else ''})" if more else ""
        raise error(f"{where} line {line}: {message}{tail}")


def _parser():
    # Untrusted input: no entity expansion, no DTD loading, no network access.
    return etree.XMLParser(resolve_entities=False, load_dtd=False, no_network=True)


def _syntax_error(where, error):
    message = " ".join(str(error.msg).split())
    return UserError(f"{where} line {error.lineno}: not well-formed XML: {message}")


def parse(path, where):
    """Parse the XML file ``path``; the root element, or :class:`UserError` naming ``where``."""
    try:
        return etree.parse(os.fspath(path), _parser()).getroot()
    except etree.XMLSyntaxError as e:
        raise _syntax_error(where, e) from None
    except OSError as e:
        raise UserError(f"{where}: cannot read the file ({e.strerror or e})") from None

