"""What the build makes once and hands on (a laser job's beam paths, a mesh's 3MF text) gives the
same bytes and values as making it again where it is used."""

from __future__ import annotations

import trimesh

import laser_fixtures as F
from cppr_fab.fabrication.laser import job_dxf_bytes, job_gcode_text, laser_job, laser_sheet
from cppr_fab.fabrication.laser.dxf import dxf_bytes
from cppr_fab.fabrication.laser.gcode import gcode_text
from cppr_fab.fabrication.threemf import mesh_xml, threemf_bytes


def test_a_laser_plan_made_once_gives_the_files_and_sheet_made_from_scratch():
    d = F.radial()
    jobs = {t: laser_job(d, t) for t in ("outer", "inner")}
    paths = {t: jobs[t].beam_paths() for t in jobs}
    for t, job in jobs.items():
        assert job_gcode_text(job, paths[t]) == gcode_text(d, t)
        assert job_dxf_bytes(job) == dxf_bytes(d, t)
        assert job_dxf_bytes(job, r12=True) == dxf_bytes(d, t, r12=True)
    assert laser_sheet(d, jobs, paths) == laser_sheet(d)


def test_a_meshs_3mf_text_made_once_gives_the_same_package():
    a, b = trimesh.creation.box(extents=(1.0, 2.0, 3.0)), trimesh.creation.icosphere(subdivisions=1)
    meta = (("Title", "t"),)
    assert (threemf_bytes([("a", mesh_xml(a)), ("b", b)], metadata=meta)
            == threemf_bytes([("a", a), ("b", b)], metadata=meta))
