"""3MF package (3D Manufacturing Format core spec 1.x) of named mesh objects, millimetres.

Written by hand with :mod:`zipfile` so the bytes are identical run to run: fixed entry order,
fixed timestamps (1980-01-01), fixed file attributes and deflate level (1), no UUIDs and no
producer metadata. Why not trimesh's exporter (``trimesh.exchange.threemf.export_3MF``, read in
trimesh 5.2.5): it stamps a fresh ``uuid.uuid4()`` on every object, build item and the build itself
(the production extension's ``p:UUID``), so the same design would give different bytes on every
run, and it needs lxml, which the project does not otherwise depend on. (Its zip entries, opened
with ``ZipFile.open(name, "w")``, get zipfile's fixed 1980-01-01 time in that version, not the wall
clock; the UUIDs alone rule it out.)

Package parts, in this order: ``[Content_Types].xml``, ``_rels/.rels``, ``3D/3dmodel.model`` and,
when printer settings are given, ``Metadata/Slic3r_PE.config``. The model has
``unit="millimeter"``, optional ``<metadata name=…>`` entries (the core spec's well-known names such
as ``Title`` and ``Description``), one ``<object type="model" name=…>`` per mesh (ids 1, 2, … in
input order) and one build item per object with no transform, so the objects keep the positions of
their vertices (the assembled design frame for the tube pair).

``Metadata/Slic3r_PE.config`` is PrusaSlicer's project configuration, as its 3MF reader
(``src/libslic3r/Format/3mf.cpp``, ``PRINT_CONFIG_FILE``) loads it: G-code-comment lines
``; key = value`` read backwards from the end of the file until the first line that is not one
(``ConfigBase::load_from_gcode_string_legacy``), so the first line — never read — is a header
comment, every other line must be a setting, each at least 10 characters long, and the key a letter
followed by at least two letters, digits or underscores. PrusaSlicer applies these settings when
it opens the file as a project (its CLI: whenever it loads the file, below any option given on the
command line). The part is declared ``text/plain`` by an ``Override`` in ``[Content_Types].xml``
(PrusaSlicer does not need it; the package conventions (OPC) want every part typed).
"""

from __future__ import annotations

import io
import re
import zipfile
from dataclasses import dataclass
from typing import Mapping, Sequence
from xml.sax.saxutils import escape, quoteattr

import numpy as np

__all__ = ["MeshXml", "mesh_xml", "threemf_bytes", "slicer_config_text", "MODEL_PATH", "SLICER_CONFIG_PATH"]

MODEL_PATH = "3D/3dmodel.model"
SLICER_CONFIG_PATH = "Metadata/Slic3r_PE.config"
_SLICER_CONFIG_HEADER = "; printer settings for PrusaSlicer, written by cppr-fab"
_CORE_NS = "http://schemas.microsoft.com/3dmanufacturing/core/2015/02"
_MODEL_REL = "http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"
_CONTENT_TYPES = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types">'
    '<Default Extension="rels" '
    'ContentType="application/vnd.openxmlformats-package.relationships+xml"/>'
    '<Default Extension="model" '
    'ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/>'
    "%s</Types>\n"
)
_CONFIG_TYPE = f'<Override PartName="/{SLICER_CONFIG_PATH}" ContentType="text/plain"/>'
#: the 3MF core spec's well-known metadata names (section 2.3.1)
METADATA_NAMES = ("Title", "Designer", "Description", "Copyright", "LicenseTerms", "Rating",
                  "CreationDate", "ModificationDate", "Application")
_KEY = re.compile(r"[A-Za-z][A-Za-z0-9_]{2,}")
_RELS = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships">'
    f'<Relationship Target="/{MODEL_PATH}" Id="rel0" Type="{_MODEL_REL}"/>'
    "</Relationships>\n"
)
# 9 significant digits: every float32 value survives the round trip, and the vertices are
# written to ~1e-9 relative (far below any printer's resolution)
_VERTEX = '<vertex x="%.9g" y="%.9g" z="%.9g"/>\n'
_TRIANGLE = '<triangle v1="%d" v2="%d" v3="%d"/>\n'
_DATE = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class MeshXml:
    """A mesh's ``<mesh>`` element as 3MF text (:func:`mesh_xml`): formatted once when the same mesh
    goes into several packages (a robot segment's assembly.3mf and the robot's)."""

    text: str


def mesh_xml(mesh, name: str = "") -> MeshXml:
    """The ``<mesh>`` element of ``mesh`` (vertices (n, 3) mm, faces (m, 3)); ``name`` for the error
    messages."""
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
        raise ValueError(f"mesh {name!r}: need (n, 3) vertices and (m, 3) faces")
    if len(f) and (f.min() < 0 or f.max() >= len(v)):
        raise ValueError(f"mesh {name!r}: face indices out of range")
    # one %-format over the flat arrays: C-speed formatting, no Python loop per vertex
    verts = (_VERTEX * len(v)) % tuple(v.ravel().tolist())
    tris = (_TRIANGLE * len(f)) % tuple(f.ravel().tolist())
    return MeshXml(f"<mesh>\n<vertices>\n{verts}</vertices>\n<triangles>\n{tris}</triangles>\n</mesh>\n")


def _object_xml(object_id: int, name: str, mesh) -> str:
    body = mesh if isinstance(mesh, MeshXml) else mesh_xml(mesh, name)
    return f'<object id="{object_id}" name={quoteattr(name)} type="model">\n{body.text}</object>\n'


def _metadata_xml(metadata: Sequence[tuple[str, str]]) -> str:
    names = [name for name, _ in metadata]
    unknown = sorted(set(names) - set(METADATA_NAMES))
    if unknown or len(set(names)) != len(names):
        raise ValueError(f"3MF metadata names must be unique and among {METADATA_NAMES}, got {names}")
    return "".join(f"<metadata name={quoteattr(n)}>{escape(str(v))}</metadata>\n" for n, v in metadata)


def model_xml(named_meshes: list[tuple[str, object]], metadata: Sequence[tuple[str, str]] = ()) -> str:
    """The ``3D/3dmodel.model`` document for the named meshes (mm), with the model's metadata
    ``(name, text)`` pairs (well-known names only, e.g. ``Title``, ``Description``) in that order."""
    names = [name for name, _ in named_meshes]
    if len(set(names)) != len(names):
        raise ValueError(f"object names must be unique, got {names}")
    objects = "".join(_object_xml(k + 1, n, m) for k, (n, m) in enumerate(named_meshes))
    items = "".join(f'<item objectid="{k + 1}"/>\n' for k in range(len(named_meshes)))
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<model unit="millimeter" xml:lang="en-US" xmlns="{_CORE_NS}">\n{_metadata_xml(metadata)}'
        f"<resources>\n{objects}</resources>\n<build>\n{items}</build>\n</model>\n"
    )


def slicer_config_text(settings: Mapping[str, str]) -> str:
    """PrusaSlicer's ``Metadata/Slic3r_PE.config`` for ``settings`` (key → value as PrusaSlicer
    writes it, e.g. ``"bed_shape": "0x0,250x0,250x210,0x210"``), in the given order; see the module
    docstring for the format. Raises ValueError for a key or value PrusaSlicer would not read."""
    if not settings:
        raise ValueError("need at least one slicer setting")
    lines = [_SLICER_CONFIG_HEADER]
    for key, value in settings.items():
        line = f"; {key} = {value}"
        if not _KEY.fullmatch(key) or any(c in str(value) for c in "\r\n") or len(line) < 10:
            raise ValueError(f"slicer setting {key!r} = {value!r}: PrusaSlicer would not read the line {line!r}")
        lines.append(line)
    return "\n".join(lines) + "\n"


def threemf_bytes(named_meshes: list[tuple[str, object]], *, metadata: Sequence[tuple[str, str]] = (),
                  slicer_config: Mapping[str, str] | None = None) -> bytes:
    """A 3MF package holding one object per (name, mesh) pair, in that order, in mm.

    ``mesh`` is anything with ``vertices`` (n, 3) and ``faces`` (m, 3) (e.g. a :class:`trimesh.Trimesh`),
    or its :func:`mesh_xml` when it goes into several packages; the vertices are written as they are
    (no transform), so objects keep their relative positions.
    ``metadata``: the model's ``(name, text)`` entries (e.g. ``("Title", …)``); ``slicer_config``:
    PrusaSlicer settings (:func:`slicer_config_text`) written as ``Metadata/Slic3r_PE.config``.
    """
    if not named_meshes:
        raise ValueError("need at least one (name, mesh) pair")
    parts = [
        ("[Content_Types].xml", _CONTENT_TYPES % (_CONFIG_TYPE if slicer_config is not None else "")),
        ("_rels/.rels", _RELS),
        (MODEL_PATH, model_xml(named_meshes, metadata)),
    ]
    if slicer_config is not None:
        parts.append((SLICER_CONFIG_PATH, slicer_config_text(slicer_config)))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for path, text in parts:
            info = zipfile.ZipInfo(path, date_time=_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # fixed (zipfile picks 0 on Windows, 3 elsewhere)
            info.external_attr = 0o644 << 16
            # deflate level 1: 4× faster than the default 6 for ~20 % more bytes (XML of numbers)
            zf.writestr(info, text.encode("utf-8"), compresslevel=1)
    return buf.getvalue()
