"""A hardened XML parser: expat with each element's line and column, DTDs and entities refused.

Text is refused except inside the elements named in ``text_in`` (BT.CPP's port descriptions,
``<input_port name="x">what x is</input_port>``), where it is kept as :attr:`XmlElement.text`.
"""

from __future__ import annotations

import xml.parsers.expat
from dataclasses import dataclass, field
from typing import Any

from rbt_cli.errors import LtmError, Problem

#: XML nesting deeper than this is refused (the LTM allows 256 levels; a plan adds wrappers).
MAX_XML_DEPTH = 2048


@dataclass
class XmlElement:
    """One element of the document, with where it starts (1-based line and column)."""

    tag: str
    attrs: dict[str, str]
    line: int
    column: int
    children: list[XmlElement] = field(default_factory=list)
    text: str = ""

    def describe(self) -> str:
        name = self.attrs.get("name") or self.attrs.get("ID")
        return f"<{self.tag} name={name!r}>" if name else f"<{self.tag}>"


class _Refused(Exception):
    def __init__(self, line: int, column: int, message: str) -> None:
        super().__init__(message)
        self.line, self.column, self.message = line, column, message


def parse_xml(data: bytes, shown: str, text_in: frozenset[str] = frozenset()) -> XmlElement:
    """Parse ``data`` with expat, keeping each element's line; DTDs and entities are refused.

    Non-blank text is refused, except directly inside an element whose tag is in ``text_in``.

    Raises :class:`LtmError` with the line and column of the first problem; never an ExpatError.
    """
    parser = xml.parsers.expat.ParserCreate()
    parser.SetParamEntityParsing(xml.parsers.expat.XML_PARAM_ENTITY_PARSING_NEVER)
    top: list[XmlElement] = []
    open_: list[XmlElement] = []

    def where() -> tuple[int, int]:
        return parser.CurrentLineNumber, parser.CurrentColumnNumber + 1

    def start(tag: str, attrs: dict[str, str]) -> None:
        line, column = where()
        element = XmlElement(tag, dict(attrs), line, column)
        if len(open_) >= MAX_XML_DEPTH:
            raise _Refused(line, column, f"elements are nested deeper than {MAX_XML_DEPTH} levels")
        (open_[-1].children if open_ else top).append(element)
        open_.append(element)

    def end(tag: str) -> None:
        open_.pop()

    def text(data: str) -> None:
        if open_ and open_[-1].tag in text_in:
            open_[-1].text += data
        elif data.strip() and open_:
            line, column = where()
            raise _Refused(line, column, f"unexpected text {data.strip()[:40]!r} inside <{open_[-1].tag}>")

    def doctype(*_: Any) -> None:
        raise _Refused(*where(), "a DOCTYPE is not supported (BT.CPP files have none)")

    def entity(*_: Any) -> None:
        raise _Refused(*where(), "entity declarations are not supported")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.CharacterDataHandler = text
    parser.StartDoctypeDeclHandler = doctype
    parser.EntityDeclHandler = entity
    try:
        parser.Parse(data, True)
    except xml.parsers.expat.ExpatError as e:
        message = xml.parsers.expat.errors.messages.get(e.code, str(e))
        raise LtmError(
            Problem(shown, path=f"line {e.lineno}, column {e.offset + 1}", message=f"invalid XML: {message}")
        ) from None
    except _Refused as e:
        raise LtmError(Problem(shown, path=f"line {e.line}, column {e.column}", message=e.message)) from None
    if not top:  # expat reports "no element found" itself; stay total
        raise LtmError(Problem(shown, message="invalid XML: no element found"))
    return top[0]
