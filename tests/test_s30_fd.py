"""Session 30, fixer fd: deeply nested TOML files (F4) and outputs on a full disk (F5)."""

from __future__ import annotations

import errno
import os
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import tdefx_pin as tp
import tdefx_pin.profiles as profiles
from tdefx_pin.cli import main
from tdefx_pin.exceptions import ConfigError
from tdefx_pin.integrity import motor_side_condition
from tdefx_pin.run_dir import OutputWriteError, is_write_fault, output_write_error
from tdefx_pin.toml_files import MAX_TOML_DEPTH, nesting_depth, parse_toml_bytes, read_toml

ROBOTS = Path(tp.__file__).parent / "robots"


def _nested(depth: int) -> str:
    """``[controller] alpha`` as an array nested ``depth`` deep (the table adds one level)."""
    return "[controller]\nalpha = " + "[" * depth + "]" * depth + "\n"


@pytest.mark.parametrize("depth", [40, 400, 5000])
def test_deep_config_is_one_config_error(tmp_path: Path, depth: int) -> None:
    path = tmp_path / "deep.toml"
    path.write_text(_nested(depth))
    with pytest.raises(ConfigError, match=f"more than {MAX_TOML_DEPTH} deep"):
        read_toml(path)


def test_dotted_and_inline_nesting_are_bounded_too() -> None:
    dotted = "[controller]\n" + ".".join(["a"] * 3000) + " = 1\n"
    inline = "[controller]\nx = " + "{a = " * 300 + "1" + "}" * 300 + "\n"
    for text in (dotted, inline):
        with pytest.raises(ConfigError, match="nests tables/arrays"):
            parse_toml_bytes(text.encode(), "x.toml", "config file")


def test_depth_limit_is_exact() -> None:
    """A file nested exactly MAX_TOML_DEPTH deep is read; one level more is refused."""
    ok = _nested(MAX_TOML_DEPTH - 2).encode()  # top level + [controller] + the arrays
    assert nesting_depth(parse_toml_bytes(ok, "ok.toml", "config file")) == MAX_TOML_DEPTH
    with pytest.raises(ConfigError):
        parse_toml_bytes(_nested(MAX_TOML_DEPTH - 1).encode(), "no.toml", "config file")


def test_nesting_depth_counts_levels() -> None:
    assert nesting_depth(3) == 0
    assert nesting_depth({}) == 1
    assert nesting_depth({"a": [1, [2]]}) == 3
    assert nesting_depth({"a": {"b": {}}, "c": [[[[]]]]}) == 5


def test_shipped_toml_files_nest_within_the_limit() -> None:
    files = [*ROBOTS.glob("*.toml"), *Path(profiles.__file__).parent.glob("*.toml")]
    assert files
    for f in files:
        assert nesting_depth(parse_toml_bytes(f.read_bytes(), f.name, "file")) <= 5


def test_deep_sidecar_from_python_is_a_tdefx_error(tmp_path: Path) -> None:
    (tmp_path / "two_link.urdf").write_bytes((ROBOTS / "two_link.urdf").read_bytes())
    (tmp_path / "two_link.toml").write_text(_nested(400))
    with pytest.raises(tp.TdefxError, match=r"robot sidecar .* nests tables/arrays"):
        tp.load_robot(tmp_path / "two_link.urdf")


def test_deep_profile_file_is_a_config_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A profile file added to the profiles folder goes through the same reader."""
    (tmp_path / "arm_deep.toml").write_text("[robot.armature]\nvalue = " + "[" * 400 + "]" * 400)
    monkeypatch.setattr(profiles, "PROFILE_DIR", tmp_path)
    with pytest.raises(ConfigError, match=r"profile 'arm_deep\.toml' nests tables/arrays"):
        profiles.list_profiles()


@pytest.mark.parametrize(
    ("code", "fault"),
    [(errno.ENOSPC, True), (errno.EDQUOT, True), (errno.EFBIG, True), (errno.EIO, True),
     (errno.EACCES, False), (errno.ENOENT, False), (errno.EISDIR, False), (errno.EROFS, False)],
)  # fmt: skip
def test_output_write_error_tells_a_fault_from_a_bad_path(code: int, fault: bool) -> None:
    """Full disk, quota, file-size limit and I/O errors are faults (exit 3); a path is input."""
    exc = OSError(code, os.strerror(code))
    error = output_write_error(Path("run.png"), exc, "--plot file")
    assert isinstance(error, ConfigError)
    assert isinstance(error, OutputWriteError) is fault
    assert is_write_fault(exc) is fault
    text = str(error)
    assert text.startswith(f"cannot write 'run.png': {os.strerror(code)}")
    assert "[Errno" not in text and "\n" not in text
    assert text.endswith("choose a writable --plot file (nothing was written)")
    assert ("free some space" in text or "ulimit -f" in text) is (code != errno.EIO and fault)


def test_motor_side_condition_names_the_failing_joints() -> None:
    """The tester's arm: B = 0.2 on both joints, ᾱ = [0.6923, 0.371]: only joint 1 breaks it."""
    sc = SimpleNamespace(joint_stiffness=np.array([1e4, 1e4]), motor_inertia=np.array([0.2, 0.2]),
                         measure_side="motor")  # fmt: skip
    got = motor_side_condition(sc, np.array([0.6923, 0.371]))
    assert got is not None
    assert got["joints"] == [1, 2] and got["failing"] == [1] and not got["holds"]
    assert motor_side_condition(sc, np.array([0.3, 0.1]))["failing"] == []  # type: ignore[index]
    # joint 2 rigid: only elastic joints are judged, whatever the rigid one's ᾱ
    rigid2 = SimpleNamespace(**{**vars(sc), "joint_stiffness": np.array([0.0, 1e4])})
    assert motor_side_condition(rigid2, np.array([5.0, 0.5]))["failing"] == [2]  # type: ignore[index]


def test_the_warning_and_report_name_only_the_failing_joint(
    capsys: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    argv = [str(ROBOTS / "two_link.urdf"), "--duration", "0.02", "--set", "joint_stiffness=1e5",
            "--set", "motor_inertia=0.5", "--set", "measure_side=motor", "--set", "armature=0",
            "--set", "alpha=0.6,2"]  # fmt: skip
    main(argv)
    out = capsys.readouterr().out
    assert "0 < alpha_i < 2 B_i = [1, 1] on joints [1, 2]: violated on joints [2]" in out
    assert "(of the elastic joints [1, 2]) on joints [2] (measure_side" in caplog.text
