"""The viewer (--html, --meshcat): playback speed, the page file, local files named by meshes."""

from __future__ import annotations

import base64
import os
import resource
import struct
import subprocess
import time
from pathlib import Path

from tdefx_pin.viewer.static_html import page_commands

from . import TWO_LINK, Case, Outcome, ends_before_the_engine, run_command

SECRET = b"TDEFX-CATALOGUE-SECRET-do-not-publish!!"[:36]
OLD_PAGE = b"<!DOCTYPE html><title>the previous page</title>\n"
# bytes: RLIMIT_FSIZE below the page (a 2 s run at speed 0.01, every logged row a frame: ~1.2 MB
# compressed), above numba's cache files (up to ~0.35 MB)
PAGE_LIMIT = 500_000

TETRA = (
    '<library_geometries><geometry id="g"><mesh><source id="p">'
    '<float_array id="pa" count="12">0 0 0 0.1 0 0 0 0.1 0 0 0 0.1</float_array>'
    '<technique_common><accessor source="#pa" count="4" stride="3"><param name="X" type="float"/>'
    '<param name="Y" type="float"/><param name="Z" type="float"/></accessor></technique_common>'
    '</source><vertices id="v"><input semantic="POSITION" source="#p"/></vertices>'
    '<triangles count="4"><input semantic="VERTEX" source="#v" offset="0"/>'
    "<p>0 2 1 0 1 3 0 3 2 1 2 3</p></triangles></mesh></geometry></library_geometries>"
    '<library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/>'
    '</node></visual_scene></library_visual_scenes><scene><instance_visual_scene url="#s"/></scene>'
)
DAE = (
    '<?xml version="1.0"?><COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" '
    'version="1.4.1"><library_images><image id="i"><init_from>TEXTURE</init_from></image>'
    f"</library_images>{TETRA}</COLLADA>"
)


def _robot(mesh_filename: str) -> dict[str, bytes]:
    """The paper's arm in ``{tmp}/robot/`` with one more visual on link2: a mesh file."""
    visual = f'<visual><geometry><mesh filename="{mesh_filename}"/></geometry></visual>'
    text = TWO_LINK.read_text().replace('<link name="link2">', f'<link name="link2">{visual}', 1)
    return {
        "robot/two_link.urdf": text.encode(),
        "robot/two_link.toml": TWO_LINK.with_suffix(".toml").read_bytes(),
    }


def _page_holds_no_secret(tmp: Path) -> None:
    text = (tmp / "run.html").read_text()
    blobs = [text.encode(), *page_commands(text)]
    for form in (SECRET, base64.b64encode(SECRET)):
        assert not any(form in b for b in blobs), "the secret file is in the page"


def _nothing_written(tmp: Path) -> None:
    assert not (tmp / "run.html").exists(), "run.html was written"


def _old_page_kept(tmp: Path) -> None:
    assert (tmp / "run.html").read_bytes() == OLD_PAGE, "the previous run.html was changed"
    left = sorted(p.name for p in tmp.iterdir())
    assert left == ["run.html"], f"files left beside it: {left}"


def _full_disk(case: Case, tmp: Path) -> Outcome:
    """Run with a file-size limit (EFBIG, like a full disk) over an existing run.html."""
    (tmp / "run.html").write_bytes(OLD_PAGE)

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (PAGE_LIMIT, PAGE_LIMIT))

    start = time.perf_counter()
    proc = subprocess.run(
        case.argv(tmp), cwd=tmp, capture_output=True, text=True, timeout=case.timeout,
        check=False, preexec_fn=limit, env={**os.environ, "COLUMNS": "200"},
    )  # fmt: skip
    return Outcome(proc.returncode, proc.stdout, proc.stderr, time.perf_counter() - start)


def _binary_stl(header: bytes) -> bytes:
    """A binary STL tetrahedron (0.1 m) whose 80-byte header holds ``header``."""
    p = [(0, 0, 0), (0.1, 0, 0), (0, 0.1, 0), (0, 0, 0.1)]
    tris = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    body = b"".join(
        struct.pack("<3f", 0, 0, 0) + b"".join(struct.pack("<3f", *p[i]) for i in t) + b"\0\0"
        for t in tris
    )
    return header.ljust(80, b" ")[:80] + struct.pack("<I", len(tris)) + body


def _absolute_texture(case: Case, tmp: Path) -> Outcome:
    """Write the texture's absolute path (known only now) into the mesh, then run."""
    mesh = tmp / "robot" / "meshes" / "part.dae"
    mesh.parent.mkdir(parents=True, exist_ok=True)
    mesh.write_text(DAE.replace("TEXTURE", str(tmp / "secret.png")))
    return run_command(case, tmp)


def _symlink_out(case: Case, tmp: Path) -> Outcome:
    """Make ``robot/meshes/link.stl`` a symlink to a mesh outside the robot's folder."""
    (tmp / "robot" / "meshes").mkdir(parents=True, exist_ok=True)
    (tmp / "robot" / "meshes" / "link.stl").symlink_to(tmp / "secret.stl")
    return run_command(case, tmp)


def _speed(id: str, value: str) -> Case:
    return Case(
        id=f"viewer-speed-{id}", what=f"--html run.html --speed {value}",
        args=("{two_link}", "--duration", "0.2", "--html", "{tmp}/run.html", "--speed", value),
        message="--speed", kept="nothing is written (rejected before the run)",
        check=_nothing_written, timeout=60,
    )  # fmt: skip


def _leak(id: str, what: str, files: dict[str, bytes], message: str, driver=None) -> Case:
    return Case(
        id=f"viewer-{id}", what=what, files={"secret.png": SECRET, **files},
        args=("{tmp}/robot/two_link.urdf", "--duration", "0.2", "--html", "{tmp}/run.html"),
        exit=0, message=message, check=_page_holds_no_secret, driver=driver, timeout=90,
        kept="the page, without the file (one warning names it); the mesh is drawn if inside",
    )  # fmt: skip


CASES = [
    _speed("tiny", "1e-300"),
    _speed("huge", "1e300"),
    _speed("zero", "0"),
    _speed("nan", "nan"),
    Case(
        id="viewer-html-device", what="--html /dev/null (a device, not a file)",
        args=("{two_link}", "--duration", "0.2", "--html", "/dev/null"),
        message="not a regular file", timeout=60,
    ),
    Case(
        id="viewer-html-disk-full", what="--html run.html over an old page, disk full mid-write",
        args=("{two_link}", "--duration", "2", "--speed", "0.01", "--html", "{tmp}/run.html"),
        exit=3, message="cannot write", driver=_full_disk, check=_old_page_kept, timeout=90,
        kept="the previous run.html as it was, no temporary file",
    ),
    _leak("dae-texture-traversal",
          "a COLLADA mesh whose texture is ../../secret.png (outside the robot's folder)",
          {"robot/meshes/part.dae": DAE.replace("TEXTURE", "../../secret.png").encode(),
           **_robot("meshes/part.dae")},
          "texture '../../secret.png' dropped (outside"),
    _leak("dae-texture-absolute", "a COLLADA mesh whose texture is an absolute path outside",
          _robot("meshes/part.dae"), "secret.png' dropped (outside", driver=_absolute_texture),
    _leak("mesh-outside", "the URDF names a mesh ../secret.stl outside its folder",
          {"secret.stl": _binary_stl(SECRET), **_robot("../secret.stl")},
          "../secret.stl (outside"),
    _leak("mesh-symlink-out", "a mesh in the robot's folder that is a symlink to one outside",
          {"secret.stl": _binary_stl(SECRET), **_robot("meshes/link.stl")},
          "meshes/link.stl (outside", driver=_symlink_out),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them), but these, which load it:
CASES = ends_before_the_engine(
    CASES,
    but=(
        "viewer-dae-texture-traversal",
        "viewer-mesh-outside",
    ),
)
