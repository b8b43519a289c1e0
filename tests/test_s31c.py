"""What a reader sees: reproducible, anonymous --html pages; the batch compile notice; settling
times as the run had them; the printed report's missing values and units."""

from __future__ import annotations

import base64
import re
import struct
import uuid

import pytest

import tdefx_pin as tp
from tdefx_pin.cli import main
from tdefx_pin.viewer import RunViewer
from tdefx_pin.viewer.static_html import page_commands

from .conftest import TWO_LINK
from .viewer_tools import arm_urdf, binary_stl, collada, decode, mesh_visual

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")

_UUID = re.compile(rb"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


@pytest.fixture(scope="module")
def short_run(two_link: tp.Robot) -> tp.SimulationResult:
    return tp.simulate(two_link, tp.make_controller("tdefxfsmc"), "uncertain", duration=0.2)


# --- 1. the --html page: reproducible and anonymous ---------------------------------------


def _gzip_members(page: str) -> list[bytes]:
    """The raw (still compressed) gzip streams the page inlines."""
    found = re.findall(r'type="application/gzip;base64">([A-Za-z0-9+/=]*)</script>', page)
    return [base64.b64decode(b) for b in found]


def test_cli_html_of_the_same_run_written_twice_is_byte_identical(tmp_path, capsys):
    pages = [tmp_path / "a.html", tmp_path / "b.html"]
    for page in pages:
        assert main([str(TWO_LINK), "--duration", "0.1", "--html", str(page)]) == 0
    capsys.readouterr()
    assert pages[0].read_bytes() == pages[1].read_bytes()


def test_page_carries_no_time_or_host_id_and_no_gzip_timestamp(two_link, short_run):
    page = RunViewer(short_run, two_link).html()
    blobs = [page.encode(), *page_commands(page)]
    ids = {m.decode() for b in blobs for m in _UUID.findall(b)}
    assert ids, "the scene's objects, geometries and materials carry ids"
    assert {uuid.UUID(i).version for i in ids} == {5}  # never uuid1 (MAC address and time)
    members = _gzip_members(page)
    assert len(members) == 2  # the viewer script and the commands
    for member in members:
        assert member[:2] == b"\x1f\x8b"
        assert struct.unpack("<I", member[4:8]) == (0,)  # MTIME: no timestamp


def test_a_mesh_arm_with_a_texture_gives_the_same_anonymous_page_twice(tmp_path):
    """Meshes (COLLADA with a texture image, binary STL) and their textures and images are
    scene elements with ids too: two loads and writes of one run give one page."""
    pil = pytest.importorskip("PIL.Image")
    folder = tmp_path / "arm"
    (folder / "meshes").mkdir(parents=True)
    pil.new("RGB", (4, 2), (255, 0, 0)).save(folder / "meshes" / "red.png")
    (folder / "meshes" / "tetra.dae").write_text(collada(["red.png"]))
    (folder / "meshes" / "tetra.stl").write_bytes(binary_stl())
    urdf = arm_urdf(folder, mesh_visual("meshes/tetra.dae") + mesh_visual("meshes/tetra.stl"))
    robot = tp.load_robot(urdf)
    result = tp.simulate(robot, tp.make_controller("tdc", robot=robot), "nominal", duration=0.02)
    pages = [RunViewer(result, tp.load_robot(urdf)).html() for _ in range(2)]
    assert pages[0] == pages[1]
    ids = {
        m.decode() for b in [pages[0].encode(), *page_commands(pages[0])] for m in _UUID.findall(b)
    }
    assert len(ids) > 6 and {uuid.UUID(i).version for i in ids} == {5}


def test_scene_ids_stay_consistent_references(two_link, short_run):
    """Every object names a geometry and a material its own command defines, and no two
    distinct scene elements share an id."""
    scene = RunViewer(short_run, two_link).scene
    objects = [decode(c)["object"] for c in scene.commands if c.kind == "set_object"]
    assert len(objects) > 4
    element_ids: dict[str, bytes] = {}
    for obj in objects:
        geometries = {g["uuid"]: g for g in obj.get("geometries", [])}
        materials = {m["uuid"]: m for m in obj.get("materials", [])}
        node = obj["object"]
        if "geometry" in node:
            assert node["geometry"] in geometries and node["material"] in materials
        for key, element in [(node["uuid"], node), *geometries.items(), *materials.items()]:
            packed = repr(sorted((k, repr(v)) for k, v in element.items())).encode()
            assert element_ids.setdefault(key, packed) == packed, f"id {key} names two things"


# --- 4. settling times are the step times the run had, k h as the decimal h carries --------


@pytest.mark.parametrize("tolerance", [0.3, 0.1, 0.03])
def test_settling_time_is_the_decimal_step_time_of_the_first_settled_step(two_link, tolerance):
    """Independent: the first logged row after the last excursion, its index k times the
    decimal step size, computed in Decimal; the summary's number is exactly that decimal
    (``1604 * 1e-4`` is 0.16040000000000001 as a float product)."""
    from decimal import Decimal

    import numpy as np

    res = tp.simulate(two_link, tp.make_controller("tdefxfsmc"), "uncertain", duration=0.4,
                      settling_tolerance=tolerance, log_every=1)  # fmt: skip
    h = res.summary["spec"]["simulation"]["dt"]
    err = res.arrays["error"]
    for j, got in enumerate(res.metrics["settling_time"]):
        outside = np.flatnonzero(np.abs(err[:, j]) > tolerance)
        assert outside.size and outside[-1] < len(err) - 1, "the joint settles inside the run"
        exact = Decimal(int(outside[-1]) + 1) * Decimal(repr(h))
        assert repr(got) == str(exact.normalize())


def test_step_time_rounds_only_the_float_noise_of_k_h():
    from decimal import Decimal

    from tdefx_pin.metrics import step_time

    for h in (1e-4, 2.5e-5, 5e-4, 1e-3, 0.01, 1e-6):
        for k in range(1, 4000, 7):
            assert step_time(k, h) == float(Decimal(k) * Decimal(repr(h))), (k, h)
    h = 1 / 3000  # 17 significant digits: nothing to round to, the product stays
    assert all(step_time(k, h) == k * h for k in range(1, 4000, 7))


# --- 2. the batch backend's compile notice: its own figure -------------------------------


def test_batch_sweep_says_the_batch_paths_compile_not_a_single_runs(tmp_path):
    """The batch path compiles its own lock-step kernels, never a run's loop: its notice is
    its own and names its own figure (``startup_time.py --batch`` measures it)."""
    from tdefx_pin.compile_notice import (
        BATCH_COMPILE_CPU_S,
        BATCH_COMPILE_NOTICE,
        COMPILE_NOTICE,
    )
    from tdefx_pin.engine.jit import compiled

    from .test_nb28_compile_notice import stderr_lines_of

    assert f"about {BATCH_COMPILE_CPU_S} CPU s" in BATCH_COMPILE_NOTICE
    assert "batch" in BATCH_COMPILE_NOTICE and BATCH_COMPILE_NOTICE != COMPILE_NOTICE
    if not compiled():
        pytest.skip("plain Python compiles nothing")
    argv = [str(TWO_LINK), "--vary", "initial_error_scale=0.5,2", "--duration", "0.01",
            "--backend", "batch", "--out", str(tmp_path / "o")]  # fmt: skip
    assert stderr_lines_of("tdefx_pin.sweep.cli", argv) == [f"tdefx-sweep: {BATCH_COMPILE_NOTICE}"]


def _startup_script():
    import importlib.util

    from .conftest import ROOT

    spec = importlib.util.spec_from_file_location(
        "startup_time", ROOT / "scripts" / "startup_time.py"
    )
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_startup_time_batch_report_checks_the_quoted_figure():
    from tdefx_pin.compile_notice import BATCH_COMPILE_CPU_S

    report = _startup_script().batch_report
    near = report([(BATCH_COMPILE_CPU_S + 2.0, 2.0), (BATCH_COMPILE_CPU_S + 3.0, 2.0)])
    assert f"= {BATCH_COMPILE_CPU_S + 0.5:.1f} CPU s; quoted {BATCH_COMPILE_CPU_S}: agrees" in near
    far = report([(2.0 * BATCH_COMPILE_CPU_S + 2.0, 2.0)])
    assert "off by more than a quarter: update BATCH_COMPILE_CPU_S" in far


# --- 5. the printed report: no unit after a missing value; the docs' unit line --------------

#: A dash followed by a unit: the unit reads as the dash's.
_DASH_UNIT = re.compile(r"—\s*(N m|N|J|s|rad|m)\b")


class _BadShape(tp.Controller):
    """u of shape (n, 1) breaks the output contract at step 0: the run does no step."""

    name = "s31c-bad-shape"

    def reset(self, n_dof, dt, horizon):
        self.n_dof = n_dof

    def compute(self, meas, ref):
        import numpy as np

        return tp.ControlOutput(u=np.zeros((self.n_dof, 1)))


def test_a_run_of_no_step_prints_a_dash_without_a_unit(two_link):
    from tdefx_pin.report import format_summary

    result = tp.simulate(two_link, _BadShape(), "uncertain", duration=0.01)
    assert result.status == "failed" and result.metrics["rnea_residual"] is None
    text = format_summary(result)
    assert "RNEA consistency residual: —  (relative —)" in text
    assert not _DASH_UNIT.search(text), _DASH_UNIT.search(text)
    assert not _DASH_UNIT.search(repr(result))


def test_a_run_with_values_keeps_its_units(two_link):
    from tdefx_pin.report import format_summary

    result = tp.simulate(two_link, tp.make_controller("tdc"), "uncertain", duration=0.01)
    text = format_summary(result)
    assert re.search(r"RNEA consistency residual: \S+ N m  \(relative \S+\)", text)
    assert re.search(r"plant energy balance residual: \S+ J", text)


def test_a_stop_without_a_recorded_time_says_no_t_equals_dash():
    from tdefx_pin.reprs import stop_cause

    summary = {"failure": {"cause": "the law raised", "joint": None}}
    assert stop_cause(summary) == "failed: the law raised"
    summary["failure"]["time"] = 0.0101
    assert stop_cause(summary) == "failed at t = 0.0101 s: the law raised"


def test_outputs_page_writes_the_unit_line_the_repr_prints(tmp_path):
    from .conftest import ROOT
    from .test_nb28_sweep_units import MIXED

    page = (ROOT / "docs" / "guide" / "outputs.md").read_text()
    assert "`max |u| [N m; N on <prismatic joints>]`" in page and "N on slide]" not in page
    urdf = tmp_path / "mixed3.urdf"
    urdf.write_text(MIXED)
    robot = tp.load_robot(urdf)
    result = tp.simulate(robot, tp.make_controller("tdc", robot=robot), "nominal", duration=0.02)
    assert "max |u| [N m; N on slider]:" in repr(result)
