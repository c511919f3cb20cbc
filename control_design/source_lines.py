"""Where each key of a TOML or JSON document is: the line numbers of error messages.

Neither :mod:`tomllib` nor :mod:`json` reports the position of a parsed key,
so study files and structure files map key paths (``("grid", "alpha")``,
``("amd", 1, "floor")``, ``("stiffness", 2)``) to line numbers here, once,
and :func:`line_of` finds the line of a path or of its nearest parent.
"""

from __future__ import annotations

import bisect
import json
import re

__all__ = ["toml_key_lines", "json_key_lines", "line_of"]

_HEADER = re.compile(r"^\s*(\[\[?)\s*([^\[\]]+?)\s*\]\]?\s*(#.*)?$")
_KEYLINE = re.compile(r"^\s*(\"[^\"]*\"|'[^']*'|[A-Za-z0-9_\-]+)\s*(?:\.[^=]*)?=")
_INLINE_KEY = re.compile(r"[{,]\s*(\"[^\"]*\"|[A-Za-z0-9_\-]+)\s*=")


def toml_key_lines(text: str) -> dict[tuple, int]:
    """Line numbers of tables and keys of a TOML document, by key path.

    ``("grid", "alpha")``, ``("records", 0, "kind")``, ``("records", 1)``
    (the table's header) ...  An approximation (tomllib reports no
    positions): enough to point at the line of a bad key or value.

    Parameters
    ----------
    text : str
        The TOML document.

    Returns
    -------
    dict of tuple to int
        Line number (from 1) of each key path.
    """
    lines: dict[tuple, int] = {}
    counts: dict[str, int] = {}
    table: tuple = ()
    for lineno, raw in enumerate(text.splitlines(), 1):
        head = _HEADER.match(raw)
        if head:
            parts = [p.strip().strip('"').strip("'") for p in head.group(2).split(".")]
            if head.group(1) == "[[":
                name = ".".join(parts)
                counts[name] = counts.get(name, -1) + 1
                table = tuple(parts) + (counts[name],)
            else:
                # [records.envelope] belongs to the last [[records]].
                if parts[0] in counts and len(parts) > 1:
                    table = (parts[0], counts[parts[0]]) + tuple(parts[1:])
                else:
                    table = tuple(parts)
            lines.setdefault(table, lineno)
            continue
        key = _KEYLINE.match(raw)
        if key:
            name = key.group(1).strip('"').strip("'")
            lines.setdefault(table + (name,), lineno)
            for sub in _INLINE_KEY.finditer(raw):
                lines.setdefault(table + (name, sub.group(1).strip('"')), lineno)
    return lines


_JSON_SPACE = re.compile(r"[ \t\n\r]*")
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)
_JSON_SCALAR = re.compile(r"[^,\]}\s]+")


def json_key_lines(text: str) -> dict[tuple, int]:
    """Line numbers of the keys and array items of a JSON document, by path.

    ``("mass",)`` is the line of the key ``"mass"``, ``("stiffness", 2)`` the
    line where the third row of ``"stiffness"`` starts.  ``text`` must be
    valid JSON (parse it with :func:`json.loads` first): this only walks it.
    Written by hand because :mod:`json` keeps no positions.

    Parameters
    ----------
    text : str
        The JSON document, valid.

    Returns
    -------
    dict of tuple to int
        Line number (from 1) of each key path.
    """
    newlines = [m.start() for m in re.finditer("\n", text)]
    lines: dict[tuple, int] = {}

    def line_at(pos: int) -> int:
        return bisect.bisect_left(newlines, pos) + 1

    def skip(pos: int) -> int:
        return _JSON_SPACE.match(text, pos).end()

    def value(pos: int, path: tuple) -> int:
        pos = skip(pos)
        lines.setdefault(path, line_at(pos))
        opener = text[pos]
        if opener in "{[":
            closer = "}" if opener == "{" else "]"
            pos, index = skip(pos + 1), 0
            while text[pos] != closer:
                if opener == "{":
                    match = _JSON_STRING.match(text, pos)
                    key = (json.loads(match.group()),)
                    lines.setdefault(path + key, line_at(pos))
                    pos = skip(match.end()) + 1  # past the ':'
                else:
                    key, index = (index,), index + 1
                pos = skip(value(pos, path + key))
                if text[pos] == ",":
                    pos = skip(pos + 1)
            return pos + 1
        match = (_JSON_STRING if opener == '"' else _JSON_SCALAR).match(text, pos)
        return match.end()

    value(0, ())
    return lines


def line_of(lines: dict[tuple, int] | None, path: tuple) -> int | None:
    """The line of ``path``, else of its nearest parent that has one, else None.

    Parameters
    ----------
    lines : dict of tuple to int, or None
        Line numbers by key path, as :func:`toml_key_lines` gives them.
    path : tuple
        The key path.

    Returns
    -------
    int or None
    """
    for n in range(len(path), 0, -1):
        line = (lines or {}).get(tuple(path[:n]))
        if line is not None:
            return line
    return None
