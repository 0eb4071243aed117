"""What a 3MF package builds, read from its XML before trimesh loads its meshes.

The 3MF core specification (3.4, 4.1) makes a part of what the ``<build>`` lists, and of
that only objects of ``type="model"`` (the default): ``support`` and ``solidsupport``
objects are support structures, removed after printing, and ``other`` ones are not
printed at all. trimesh keeps no object type and placed them all, so a support tower or
a reference block came out as one more part to hold. :func:`parts_package` gives the
package with only the parts built, for trimesh to read as it reads any 3MF.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

from lxml import etree

from ..errors import InputError

__all__ = ["READ_ERRORS", "parts_package"]

#: What reading a damaged package raises; trimesh then names the damage in its own words.
READ_ERRORS = (ValueError, LookupError, OSError, zipfile.BadZipFile, etree.LxmlError)

#: Object types that are no part (3MF core specification, 4.1, ``ST_ObjectType``).
_NOT_PARTS = frozenset({"support", "solidsupport", "other"})

#: A parser for the XML parts of a package: no entities expanded, nothing fetched.
_SAFE_XML = etree.XMLParser(resolve_entities=False, no_network=True)


def parts_package(path: Path) -> tuple[io.BytesIO | None, dict[str, int]]:
    """The 3MF at ``path`` with the build items of objects that are no part taken out, and
    how many of each type were; ``(None, {})`` when there are none (read ``path`` as it
    is) or the package cannot be read here (trimesh reports what is wrong with it).

    Raises
    ------
    InputError
        The build lists no item at all, or only objects that are no part.
    """
    try:
        with zipfile.ZipFile(path) as package:
            names = package.namelist()
            models = {name: etree.fromstring(package.read(name), _SAFE_XML)
                      for name in names if name.lower().endswith(".model")}
            left_out = _drop_non_parts(models, source=str(path))
            if not left_out:
                return None, {}
            buffer = io.BytesIO()
            with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as out:
                for name in names:
                    out.writestr(name, etree.tostring(models[name], xml_declaration=True,
                                                      encoding="UTF-8")
                                 if name in models else package.read(name))
    except READ_ERRORS:
        return None, {}
    buffer.seek(0)
    return buffer, left_out


def _drop_non_parts(models: dict[str, etree._Element], *, source: str) -> dict[str, int]:
    """Take the build items of objects that are no part out of ``models`` (package part
    name: parsed model), in place; how many of each type were taken.

    Raises
    ------
    InputError
        The builds list no item, or only objects that are no part."""
    kinds = {(name.lstrip("/").lower(), obj.get("id")): obj.get("type", "model")
             for name, model in models.items()
             for obj in model.xpath("./*[local-name()='resources']/*[local-name()='object']")}
    items = [(name, item) for name, model in models.items()
             for item in model.xpath("./*[local-name()='build']/*[local-name()='item']")]
    if models and not items:
        # trimesh fails on it with KeyError('world'), which names nothing of the file
        raise InputError("places no object: its <build> lists no <item> (a 3MF prints only "
                         "what its build lists)", source=source)
    left_out: dict[str, int] = {}
    for name, item in items:
        # an item of the production extension names the model part holding its object
        where = next((v for k, v in item.attrib.items() if k.rpartition("}")[2] == "path"),
                     name)
        kind = kinds.get((where.lstrip("/").lower(), item.get("objectid")), "model")
        if kind in _NOT_PARTS:
            item.getparent().remove(item)
            left_out[kind] = left_out.get(kind, 0) + 1
    if items and sum(left_out.values()) == len(items):
        raise InputError(f"builds no part: every object its <build> lists is of type "
                         f"{' or '.join(sorted(left_out))} (3MF: not printed as a part)",
                         source=source)
    return left_out
