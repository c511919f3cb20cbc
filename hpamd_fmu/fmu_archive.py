"""An FMU as a file: the zip written whole, its build description, its stable GUID.

Shared by every model's build (:mod:`hpamd_fmu.build`, the ground motion of
:mod:`hpamd_fmu.ground_motion`): the archive has fixed dates and modes, so
the same files give the same bytes.
"""

from __future__ import annotations

import hashlib
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from control_design.files import atomic_file

__all__ = ["stable_guid", "content_hash", "write_fmu_archive", "build_description"]


def stable_guid(*parts: str) -> str:
    """A GUID that is a hash of ``parts`` (the same build inputs, the same GUID).

    Parameters
    ----------
    *parts : str
        The build inputs the GUID stands for.

    Returns
    -------
    str
        ``{xxxxxxxx-xxxx-5xxx-...}``, a version-5 UUID in braces.
    """
    digest = hashlib.sha256("\0".join(parts).encode()).digest()
    return "{" + str(uuid.UUID(bytes=digest[:16], version=5)) + "}"


def content_hash(*parts: str) -> str:
    """12 hex digits of a hash of ``parts`` (names of shipped scripts).

    Parameters
    ----------
    *parts : str
        The texts hashed (a script's source).

    Returns
    -------
    str
        The first 12 hex digits of their SHA-256.
    """
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:12]


def write_fmu_archive(out: Path, files: dict[str, bytes]) -> Path:
    """Write the FMU ``out`` (a zip of ``files``) completely or not at all.

    Parameters
    ----------
    out : path
        The ``.fmu`` file; its folder is created if missing.
    files : dict
        Name in the archive -> bytes.

    Returns
    -------
    Path
        ``out``.
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_file(out) as tmp_out, zipfile.ZipFile(tmp_out, "w", zipfile.ZIP_DEFLATED) as z:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, files[name])
    return out


def build_description(model: str, c_files: list[str], fmi_version: int = 2) -> bytes:
    """``sources/buildDescription.xml`` of a native FMU's C files.

    Parameters
    ----------
    model : str
        The model identifier.
    c_files : list of str
        The C files under ``sources/``, compiled together.
    fmi_version : int
        2 or 3.

    Returns
    -------
    bytes
        The XML document, UTF-8.
    """
    root = ET.Element("fmiBuildDescription", fmiVersion=f"{fmi_version}.0")
    conf = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model)
    # No fused multiply-add: the sources say so themselves (hpamd_core.h's
    # pragmas, for any compiler); the option is for tools that pass it on.
    files = ET.SubElement(conf, "SourceFileSet", language="C99",
                          compilerOptions="-ffp-contract=off")
    for name in c_files:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(conf, "Library", name="m")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
