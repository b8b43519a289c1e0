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
from .viewer_tools import decode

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
