"""URDF text as XML elements, the one place mm_drake reads and writes the XML itself.

Two readers, as each caller always used:

- ``ParseUrdfXml`` (and ``LineTree``, which keeps every element's line number so that errors
  name the file and the line) reads with expat *without* namespace processing, so that prefixed
  tags such as ``drake:...`` or gazebo's ``sensor:ray`` stay as written, as Drake's parser reads
  them; a malformed file is a ValueError naming where and the line.
- ``ElementFromText`` / ``ElementFromFile``: the standard library's reader
  (``xml.etree.ElementTree``), raising its ``XmlError`` (``ParseError``) for the caller to
  word.

Writing: ``UrdfText`` (the element as text), ``DocumentText`` (indented, with the XML
declaration: a file a person reads), ``FormatNumbers`` (each number as ``repr``, -0 as 0, so a
file round-trips to the bit), and the builders every module that adds to a description uses:
``Element``, ``SubElement``, ``Comment``, ``SetOrigin``, ``AddInertial``, ``AddFixedJoint``,
``RemoveChildren``.

Comments are dropped by both readers.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING
from xml.parsers import expat

if TYPE_CHECKING:
    from collections.abc import Iterable, Sequence

__all__ = [
    "Comment",
    "DocumentText",
    "Element",
    "ElementFromFile",
    "ElementFromText",
    "FormatNumbers",
    "LineTree",
    "ParseUrdfXml",
    "RemoveChildren",
    "SetOrigin",
    "SubElement",
    "AddFixedJoint",
    "AddInertial",
    "UrdfText",
    "XmlElement",
    "XmlError",
]

#: An element of a URDF's XML tree.
XmlElement = ET.Element
#: What the standard library's reader raises for malformed XML.
XmlError = ET.ParseError
#: A new element (``Element(tag, attributes)``).
Element = ET.Element
#: A new child of an element (``SubElement(parent, tag, attributes)``).
SubElement = ET.SubElement
#: A comment element (``Comment(text)``).
Comment = ET.Comment


# ---- reading ---------------------------------------------------------------------------------
class LineTree:
    """An ElementTree built with expat (no namespace processing), with every element's line
    number: ``root`` the root element, ``At(element)`` ``"where:line"``."""

    def __init__(self, data: bytes, where: str) -> None:
        self.lines = {}
        builder = ET.TreeBuilder()
        parser = expat.ParserCreate()

        def Start(tag, attrs):
            self.lines[id(builder.start(tag, attrs))] = parser.CurrentLineNumber

        parser.StartElementHandler = Start
        parser.EndElementHandler = builder.end
        parser.CharacterDataHandler = builder.data
        parser.buffer_text = True
        try:
            parser.Parse(data, True)
        except expat.ExpatError as err:
            raise ValueError(f"{where}:{err.lineno}: malformed XML: "
                             f"{expat.ErrorString(err.code)} (column {err.offset + 1})") from None
        self.root = builder.close()
        self.where = where

    def At(self, element: XmlElement) -> str:
        return f"{self.where}:{self.lines.get(id(element), '?')}"


def ParseUrdfXml(data: bytes, where: str) -> XmlElement:
    """The root element of URDF text, read with expat without namespace processing (so that
    prefixed tags such as gazebo's ``sensor:ray`` stay as written, as Drake's parser reads them);
    a ValueError naming ``where`` and the line if the XML is malformed. Comments are dropped."""
    return LineTree(data, where).root


def ElementFromText(text: str) -> XmlElement:
    """The root element of XML text, read by the standard library (``XmlError`` if malformed)."""
    return ET.fromstring(text)


def ElementFromFile(path: str | os.PathLike[str]) -> XmlElement:
    """The root element of an XML file, read by the standard library (``XmlError`` if
    malformed, OSError if unreadable)."""
    return ET.parse(path).getroot()


# ---- writing ---------------------------------------------------------------------------------
def UrdfText(root: XmlElement) -> str:
    """The element (and everything in it) as text."""
    return ET.tostring(root, encoding="unicode")


def DocumentText(root: XmlElement, indent: str = "  ") -> str:
    """A URDF file's text: the XML declaration, the tree indented by ``indent``, a final
    newline."""
    ET.indent(root, space=indent)
    return '<?xml version="1.0"?>\n' + UrdfText(root) + "\n"


def FormatNumbers(values: Iterable[float]) -> str:
    """Numbers for an attribute: each ``repr`` (17 significant digits at most, exact), -0 as 0,
    separated by spaces."""
    return " ".join(repr(float(v) + 0.0) for v in values)


def RemoveChildren(element: XmlElement, tags: str | Sequence[str]) -> int:
    """Removes every child of ``element`` with one of ``tags``; how many went."""
    tags = (tags,) if isinstance(tags, str) else tuple(tags)
    count = 0
    for tag in tags:
        for child in element.findall(tag):
            element.remove(child)
            count += 1
    return count


def SetOrigin(element: XmlElement, xyz: Iterable[float], rpy: Iterable[float] | str) -> None:
    """Replaces the ``<origin>`` of ``element`` by one at ``xyz``/``rpy`` (numbers, or the
    attribute's text), put first."""
    RemoveChildren(element, "origin")
    element.insert(0, ET.Element("origin", {
        "xyz": FormatNumbers(xyz), "rpy": rpy if isinstance(rpy, str) else FormatNumbers(rpy)}))


def AddInertial(link: XmlElement, mass: str, inertia: dict[str, str],
                xyz: str = "0 0 0", rpy: str = "0 0 0") -> XmlElement:
    """Adds an ``<inertial>`` (origin, mass, inertia; every value the attribute's text) to a
    ``<link>``; returns it."""
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", {"xyz": xyz, "rpy": rpy})
    ET.SubElement(inertial, "mass", {"value": mass})
    ET.SubElement(inertial, "inertia", inertia)
    return inertial


def AddFixedJoint(root: XmlElement, name: str, parent: str, child: str,
                  xyz: str = "0 0 0", rpy: str = "0 0 0", origin_first: bool = False
                  ) -> XmlElement:
    """Adds a ``fixed`` joint from ``parent`` to ``child`` at the origin ``xyz``/``rpy`` (the
    attributes' text) to a ``<robot>``; its ``<origin>`` first or after parent and child."""
    joint = ET.SubElement(root, "joint", {"name": name, "type": "fixed"})
    if origin_first:
        ET.SubElement(joint, "origin", {"xyz": xyz, "rpy": rpy})
    ET.SubElement(joint, "parent", {"link": parent})
    ET.SubElement(joint, "child", {"link": child})
    if not origin_first:
        ET.SubElement(joint, "origin", {"xyz": xyz, "rpy": rpy})
    return joint
