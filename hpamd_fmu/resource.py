"""The parameter file in an FMU's ``resources/`` (both kinds read it).

One line per entry, ``name value value ...``; the entries of :data:`WORDS`
(and ``coupling_<j>``) hold one word, those of :data:`WORD_LISTS` several
(variable names; ``variables`` names every variable in value-reference
order); numbers are written as C99 hexadecimal floats (``float.hex``),
which the C core reads exactly with its own reader, whatever the host's
locale (``strtod`` takes the locale's radix), and ``float.fromhex`` in
Python; ``#`` starts a comment line.  The last line, ``checksum`` and 16
hexadecimal digits, is the FNV-1a (64-bit) hash of every byte before it:
the native FMUs refuse a file whose content does not match it.  The build
writes the file; the native C core (``hpamd_common.c``) and the pythonfmu
scripts read it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

__all__ = ["RESOURCE_FILE", "FORMAT", "WORDS", "WORD_LISTS", "format_parameter_file",
           "parse_parameter_file", "is_word", "checksum"]

RESOURCE_FILE = "hpamd_parameters.txt"
FORMAT = 2
_CHECKSUM = "checksum"


def checksum(data: bytes) -> str:
    """FNV-1a (64-bit) of ``data`` as 16 hexadecimal digits (``hpamd_fnv1a`` in C).

    Written by hand: no library has it, and it has to be the C core's own.

    Parameters
    ----------
    data : bytes
        The file's body, up to its ``checksum`` line.

    Returns
    -------
    str
        16 lower-case hexadecimal digits.
    """
    h = 1469598103934665603
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return f"{h:016x}"


def _number(x: float) -> str:
    x = float(x)
    if math.isnan(x):
        raise ValueError("the parameter file holds no NaN")
    return x.hex()


def format_parameter_file(model: str, entries: Mapping[str, object], guid: str = "") -> str:
    """The text of the parameter file.

    Parameters
    ----------
    model : str
        Model identifier, checked by the FMU.
    entries : mapping
        Name -> float, sequence of floats (written flat, row-major), str
        (one word) or, for the names in :data:`WORD_LISTS`, a sequence of words.
    guid : str
        The FMU's GUID (the native binary, shared by every build, checks the
        host's GUID against it); empty while the GUID is being computed.

    Returns
    -------
    str
        The file's text, ending with its checksum line.
    """
    lines = ["# HP-AMD FMU parameters, written by 'hpamd fmu build'; numbers are C99 "
             "hexadecimal floats", f"format {FORMAT}", f"model {model}"]
    if guid:
        lines.append(f"guid {guid}")
    for name, value in entries.items():
        words = [value] if isinstance(value, str) else list(value) if name in WORD_LISTS else None
        if words is not None:
            for word in words:
                if not isinstance(word, str) or not word or any(c.isspace() for c in word):
                    raise ValueError(f"{name}: a word without spaces is needed, got {word!r}")
            lines.append(" ".join([name] + words))
        elif isinstance(value, Iterable):
            flat = [float(x) for x in _flatten(value)]
            lines.append(" ".join([name] + [_number(x) for x in flat]))
        else:
            lines.append(f"{name} {_number(value)}")
    body = "\n".join(lines) + "\n"
    return body + f"{_CHECKSUM} {checksum(body.encode())}\n"


def _flatten(value):
    for item in value:
        if isinstance(item, Iterable) and not isinstance(item, str):
            yield from _flatten(item)
        else:
            yield item


#: Entries that are one word, not numbers (also ``coupling_<j>``).
WORDS = ("model", "guid", "coupling", "hysteresis")
#: Entries that are several words.
WORD_LISTS = ("input_names", "output_names", "parameter_names", "variables",
              "build_coupling")


def is_word(name: str) -> bool:
    """Whether the entry ``name`` is one word (not numbers).

    Parameters
    ----------
    name : str
        The entry's name.

    Returns
    -------
    bool
        True for :data:`WORDS` and ``coupling_<j>``.
    """
    return name in WORDS or name.startswith("coupling_")


def parse_parameter_file(text: str, source: str = RESOURCE_FILE) -> dict:
    """Read a parameter file's text, checking its checksum.

    Parameters
    ----------
    text : str
        The file's text.
    source : str
        The file's name in error messages.

    Returns
    -------
    dict
        Name -> list of floats, the word of a one-word entry, or the words of
        :data:`WORD_LISTS`.

    Raises
    ------
    ValueError
        Naming ``source`` and the line, for a malformed line or a checksum
        that does not match.
    """
    out = {}
    for lineno, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.startswith("#"):
            continue
        name, *values = line.split()
        if name == _CHECKSUM:
            body = text[:text.rfind(f"\n{_CHECKSUM} ") + 1].encode()
            if values != [checksum(body)]:
                raise ValueError(f"{source}, line {lineno}: the content does not match its "
                                 "checksum (the file was changed after the build)")
            continue
        if not values:
            raise ValueError(f"{source}, line {lineno}: '{name}' has no value")
        if name in WORD_LISTS:
            out[name] = values
            continue
        if is_word(name):
            if len(values) != 1:
                raise ValueError(f"{source}, line {lineno}: '{name}' needs one word")
            out[name] = values[0]
            continue
        try:
            out[name] = [float.fromhex(v) for v in values]
        except ValueError:
            raise ValueError(f"{source}, line {lineno}: '{name}': not numbers") from None
    return out
