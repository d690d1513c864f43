"""Exporters: pure functions from meshes or outlines to the bytes of a fabrication file.

Nothing here touches the file system; the CLI writes what these return. Every exporter is
deterministic: the same input gives byte-identical output (no timestamps, UUIDs or paths).

* :mod:`cppr_fab.export.stl` — binary STL (mm), zeroed header.
* :mod:`cppr_fab.export.threemf` — 3MF package of named objects (unit millimetre).
"""
