"""A result or comparison folder from elsewhere is read as untrusted (never through a link).

``SimulationResult.load`` and ``Comparison.load`` read folders a user may have been sent:
a symbolic link planted inside one (``summary.json``, ``timeseries.npz``, ``compare.csv``, a
controller's folder) could make the reader take another run's files, or any file of the
machine, for this result's; a ``compare.csv`` row could name a folder outside (``..``); and a
small ``timeseries.npz`` can declare more bytes than the machine has. Each is refused with
one ``ConfigError`` line. The folder itself may be a link: the caller named it.
"""

from __future__ import annotations

import os
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

import tdefx_pin as tp
from tdefx_pin import result as result_module
from tdefx_pin.exceptions import ConfigError


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two short runs of the paper's arm saved as a comparison (a folder per controller)."""
    robot = tp.load_robot("two_link")
    out = tmp_path_factory.mktemp("cmp") / "c"
    tp.compare(robot, [tp.TDC(), tp.CTC()], "nominal", duration=0.01).save(out)
    return out


def _copy(saved: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(saved, copy, symlinks=True)
    return copy


def test_a_saved_comparison_and_its_runs_load(saved: Path, tmp_path: Path) -> None:
    copy = _copy(saved, tmp_path)
    link = tmp_path / "named-link"
    link.symlink_to(copy, target_is_directory=True)  # the folder the caller names may be a link
    assert list(tp.Comparison.load(link).results) == ["tdc", "ctc"]
    assert tp.SimulationResult.load(link / "tdc").summary["controller"] == "tdc"


@pytest.mark.parametrize("name", ["summary.json", "timeseries.npz"])
def test_a_linked_file_inside_a_result_folder_is_refused(
    saved: Path, tmp_path: Path, name: str
) -> None:
    copy = _copy(saved, tmp_path)
    # the other run's file, through a link: the reader would take it for this run's
    (copy / "tdc" / name).unlink()
    (copy / "tdc" / name).symlink_to(copy / "ctc" / name)
    with pytest.raises(ConfigError, match="symbolic link") as err:
        tp.SimulationResult.load(copy / "tdc")
    assert "\n" not in str(err.value)


def test_a_linked_compare_table_is_refused(saved: Path, tmp_path: Path) -> None:
    copy = _copy(saved, tmp_path)
    (tmp_path / "table.csv").write_bytes((copy / "compare.csv").read_bytes())
    (copy / "compare.csv").unlink()
    (copy / "compare.csv").symlink_to(tmp_path / "table.csv")
    with pytest.raises(ConfigError, match="symbolic link"):
        tp.Comparison.load(copy)


def test_a_linked_controller_folder_is_refused(saved: Path, tmp_path: Path) -> None:
    copy = _copy(saved, tmp_path)
    elsewhere = tmp_path / "elsewhere"
    shutil.move(copy / "ctc", elsewhere)
    (copy / "ctc").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(ConfigError, match="'ctc' is a symbolic link, not the folder of a run"):
        tp.Comparison.load(copy)


@pytest.mark.parametrize("name", ["..", "../outside", "/abs", "", "a\\b"])
def test_a_compare_row_naming_a_folder_outside_is_refused(
    saved: Path, tmp_path: Path, name: str
) -> None:
    copy = _copy(saved, tmp_path)
    shutil.copytree(copy / "ctc", tmp_path / "outside")  # a real run, outside the folder
    text = (copy / "compare.csv").read_text()
    (copy / "compare.csv").write_text(text.replace("\nctc,", f"\n{name},"))
    # the row's folder is its name made safe (folder_names: '..' -> '_'), never 'outside'
    with pytest.raises(ConfigError, match="which has no folder"):
        tp.Comparison.load(copy)


def _largest_array_bytes(npz: Path) -> int:
    with np.load(npz) as arrays:
        return max(arrays[k].nbytes for k in arrays.files)


def test_a_series_larger_than_memory_is_refused(
    saved: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    copy = _copy(saved, tmp_path)
    largest = _largest_array_bytes(copy / "tdc" / "timeseries.npz")
    # the machine's memory as the bound: just below the largest array, then at it
    monkeypatch.setattr(result_module, "memory_bytes", lambda: largest - 1)
    with pytest.raises(ConfigError, match="GB its run can have logged or this machine's memory"):
        tp.SimulationResult.load(copy / "tdc")
    with np.load(copy / "tdc" / "timeseries.npz") as arrays:
        total = sum(arrays[k].nbytes for k in arrays.files)
    monkeypatch.setattr(result_module, "memory_bytes", lambda: total)  # all of it fits
    assert tp.SimulationResult.load(copy / "tdc").summary["controller"] == "tdc"


def _replace_member(npz: Path, name: str, array: np.ndarray) -> None:
    """Rewrite ``npz`` with member ``name`` holding ``array`` (deflated), the comment kept."""
    with zipfile.ZipFile(npz) as zf:
        members = {i.filename: zf.read(i) for i in zf.infolist()}
        comment = zf.comment
    forged = npz.with_suffix(".npy")
    np.save(forged, array)
    members[name] = forged.read_bytes()
    os.unlink(npz)
    with zipfile.ZipFile(npz, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.comment = comment
        for member, data in members.items():
            zf.writestr(member, data)


def test_an_array_larger_than_the_run_logged_is_refused_unpacked(
    saved: Path, tmp_path: Path
) -> None:
    """A deflated 80 MB of zeros (about 80 kB on disk) for a run of a few rows."""
    copy = _copy(saved, tmp_path)
    npz = copy / "tdc" / "timeseries.npz"
    _replace_member(npz, "q.npy", np.zeros((10**7,)))
    assert npz.stat().st_size < 2_000_000
    refused = r"q\.npy holds 0\.08 GB, more than the [0-9.e-]+ GB its run can have logged"
    with pytest.raises(ConfigError, match=refused):
        tp.SimulationResult.load(copy / "tdc")


def test_a_series_of_another_run_is_refused_before_it_is_unpacked(
    saved: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    copy = _copy(saved, tmp_path)
    shutil.copy(copy / "ctc" / "timeseries.npz", copy / "tdc" / "timeseries.npz")
    monkeypatch.setattr(np, "load", lambda *a, **k: pytest.fail("an array was unpacked"))
    with pytest.raises(ConfigError, match="holds files of two runs") as err:
        tp.SimulationResult.load(copy / "tdc")
    assert "save a run into it" in str(err.value) and "--force" not in str(err.value)


def test_an_array_header_larger_than_its_member_is_refused(saved: Path, tmp_path: Path) -> None:
    """A member whose .npy header declares ~10^15 bytes (a few bytes in the zip)."""
    copy = _copy(saved, tmp_path)
    npz = copy / "tdc" / "timeseries.npz"
    with zipfile.ZipFile(npz) as zf:
        members = {i.filename: zf.read(i) for i in zf.infolist()}
        comment = zf.comment
    name = next(iter(members))
    header = np.lib.format.header_data_from_array_1_0(np.zeros(1))
    header["shape"] = (10**14,)
    forged = npz.with_suffix(".forged")
    with open(forged, "wb") as f:
        np.lib.format.write_array_header_1_0(f, header)
        f.write(b"\0" * 64)
    members[name] = forged.read_bytes()
    os.unlink(npz)
    with zipfile.ZipFile(npz, "w") as zf:
        zf.comment = comment
        for member, data in members.items():
            zf.writestr(member, data)
    with pytest.raises(ConfigError, match="cannot read a result") as err:
        tp.SimulationResult.load(copy / "tdc")
    assert "\n" not in str(err.value)


def test_many_planted_arrays_are_refused_before_any_is_unpacked(
    saved: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each member under the per-array bound, but more of them than a run logs, or than memory."""
    copy = _copy(saved, tmp_path)
    npz = copy / "tdc" / "timeseries.npz"
    with np.load(npz) as arrays:
        total = sum(arrays[k].nbytes for k in arrays.files)
    with zipfile.ZipFile(npz) as zf:
        members = {i.filename: zf.read(i) for i in zf.infolist()}
        comment = zf.comment
    small = npz.with_suffix(".npy")
    np.save(small, np.zeros(8))
    planted = dict(members)
    for k in range(result_module.MAX_SERIES_ARRAYS):
        planted[f"extra{k}.npy"] = small.read_bytes()
    os.unlink(npz)
    with zipfile.ZipFile(npz, "w") as zf:
        zf.comment = comment
        for member, data in planted.items():
            zf.writestr(member, data)
    monkeypatch.setattr(np, "load", lambda *a, **k: pytest.fail("an array was unpacked"))
    with pytest.raises(ConfigError, match="more than the 64 a run logs"):
        tp.SimulationResult.load(copy / "tdc")
    # the run's own arrays, but more than memory together (memory just below their sum,
    # above the largest): refused as a whole, still before any is unpacked
    os.unlink(npz)
    with zipfile.ZipFile(npz, "w") as zf:
        zf.comment = comment
        for member, data in members.items():
            zf.writestr(member, data)
    monkeypatch.setattr(result_module, "memory_bytes", lambda: total - 1)
    with pytest.raises(ConfigError, match="GB of arrays, more than this machine's"):
        tp.SimulationResult.load(copy / "tdc")
