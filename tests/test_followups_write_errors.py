"""A result that cannot be written says why; only a full disk or quota asks for space."""

from __future__ import annotations

import errno
import os

import pytest

from tdefx_pin import run_dir
from tdefx_pin.run_dir import ResultWriteError
from tdefx_pin.sweep import SweepSpec, parse_axis, run_sweep
from tdefx_pin.sweep import runner as runner_mod
from tdefx_pin.sweep.output import SweepWriteError

from .conftest import TWO_LINK


def _failing(code: int):
    def fail(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    return fail


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT])
def test_a_full_disk_or_quota_asks_for_space(paper_run, tmp_path, monkeypatch, code):
    monkeypatch.setattr(run_dir, "_fsync_dir", _failing(code))
    with pytest.raises(ResultWriteError) as err:
        paper_run.save(tmp_path / "o")
    assert os.strerror(code) in str(err.value)
    assert "free some space" in str(err.value)


@pytest.mark.parametrize("code", [errno.EACCES, errno.EIO, errno.EROFS])
def test_another_write_error_says_what_it_is_and_asks_for_no_space(
    paper_run, tmp_path, monkeypatch, code
):
    monkeypatch.setattr(run_dir, "_fsync_dir", _failing(code))
    with pytest.raises(ResultWriteError) as err:
        paper_run.save(tmp_path / "o")
    text = str(err.value)
    assert f"{os.strerror(code)} ({errno.errorcode[code]})" in text
    assert "space" not in text and "choose a writable directory" in text  # save(directory)
    assert not (tmp_path / "o" / "summary.json").exists()


def _sweep(tmp_path, monkeypatch, code: int) -> str:
    monkeypatch.setattr(runner_mod, "write_run_files", _failing(code))
    spec = SweepSpec(TWO_LINK, [parse_axis("initial_error_scale=0.5,1")],
                     simulation={"duration": 0.01})  # fmt: skip
    with pytest.raises(SweepWriteError) as err:
        run_sweep(spec, tmp_path / "s", backend="serial")
    return str(err.value)


def test_a_sweep_on_a_full_disk_asks_for_space_then_resume(tmp_path, monkeypatch):
    text = _sweep(tmp_path, monkeypatch, errno.ENOSPC)
    assert "(No space left on device)" in text
    assert "free some space, then call run_sweep again with resume=True" in text


def test_a_sweep_that_may_not_write_says_so_and_asks_for_no_space(tmp_path, monkeypatch):
    text = _sweep(tmp_path, monkeypatch, errno.EACCES)
    assert "cannot write the files of run r0000 (Permission denied (EACCES))" in text
    assert "space" not in text
    assert "fix that, then call run_sweep again with resume=True to finish" in text


def test_a_file_size_limit_asks_to_raise_it(tmp_path, monkeypatch):
    text = _sweep(tmp_path, monkeypatch, errno.EFBIG)
    assert "(File too large)" in text and "raise the file-size limit (ulimit -f)" in text
    assert "free some space" not in text
