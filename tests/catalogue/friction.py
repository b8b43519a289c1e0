"""Joint friction: the URDF's <dynamics>, the friction scenario and the urdf_dynamics switch."""

from __future__ import annotations

import json
from pathlib import Path

from . import Case, ends_before_the_engine

_LINK = (
    '<link name="{name}"><inertial><mass value="1"/><origin xyz="0.5 0 0"/>'
    '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
)
_JOINT = ('<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
          '<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="100" velocity="10"/>'
          '<dynamics {dynamics}/></joint>')  # fmt: skip


def arm(dynamics: str) -> bytes:
    """A one-joint arm whose joint has ``<dynamics {dynamics}/>``."""
    body = '<link name="base"/>' + _LINK.format(name="l1") + _JOINT.format(dynamics=dynamics)
    return f'<robot name="fr">{body}</robot>'.encode()


def _nothing_written(tmp: Path) -> None:
    assert not (tmp / "out" / "summary.json").exists(), "a refused run wrote summary.json"


def _recorded(flag: bool, damping: list[float], friction: list[float]):
    def check(tmp: Path) -> None:
        s = json.loads((tmp / "out" / "summary.json").read_text())["parameters"]["scenario"]
        assert s["urdf_dynamics"] is flag, s["urdf_dynamics"]
        assert s["urdf_damping"] == damping and s["urdf_friction"] == friction, s

    return check


def _run(id: str, what: str, args: tuple[str, ...], message: str, robot: str = "{two_link}",
         files: dict[str, bytes] | None = None, exit: int = 2, check=_nothing_written,
         kept: str = "nothing is written") -> Case:  # fmt: skip
    return Case(id=f"friction-{id}", what=what, files=files or {}, exit=exit, message=message,
                args=(robot, "--duration", "0.01", "--out", "{tmp}/out", *args),
                check=check, kept=kept)  # fmt: skip


CASES = [
    _run("negative-damping", 'a URDF joint with <dynamics damping="-0.3">', (),
         "has <dynamics damping=\"-0.3\">; give a finite value >= 0 [N m s/rad]",
         robot="{tmp}/arm.urdf", files={"arm.urdf": arm('damping="-0.3" friction="0.1"')}),
    _run("negative-friction", 'a URDF joint with <dynamics friction="-1">', (),
         "has <dynamics friction=\"-1\">; give a finite value >= 0 [N m]",
         robot="{tmp}/arm.urdf", files={"arm.urdf": arm('friction="-1"')}),
    _run("flag-not-boolean", "--set urdf_dynamics=maybe", ("--set", "urdf_dynamics=maybe"),
         "'urdf_dynamics' = 'maybe' is not true or false: give true or false (or 1 or 0)"),
    _run("flag-half", "--set urdf_dynamics=0.5", ("--set", "urdf_dynamics=0.5"),
         "'urdf_dynamics' = '0.5' is not true or false"),
    _run("negative-coulomb", "--scenario friction --set coulomb=-1",
         ("--scenario", "friction", "--set", "coulomb=-1"),
         "'coulomb' = -1 is outside its valid range >= 0 N m"),
    _run("zero-stribeck-velocity", "--scenario friction --set stribeck_velocity=0",
         ("--scenario", "friction", "--set", "stribeck_velocity=0"),
         "'stribeck_velocity' = 0 is outside its valid range > 0 rad/s"),
    _run("per-joint-length", "--scenario friction --set coulomb=1,2,3 on a 2-joint arm",
         ("--scenario", "friction", "--set", "coulomb=1,2,3"),
         "'coulomb' has 3 values but the robot has 2 joints"),
    _run("param-without-scenario", "--set coulomb=1 without the friction scenario",
         ("--set", "coulomb=1"), "--scenario uncertain,friction", exit=0,
         check=_recorded(True, [0.0, 0.0], [0.0, 0.0]),
         kept="the run, with a warning that coulomb has no effect"),
    _run("urdf-dynamics-recorded", "a URDF with <dynamics> run as is", (), "", exit=0,
         robot="{tmp}/arm.urdf", files={"arm.urdf": arm('damping="0.3" friction="0.7"')},
         check=_recorded(True, [0.3], [0.7]),
         kept="the run; summary.json records urdf_dynamics = true and the values that act"),
    _run("urdf-dynamics-dropped", "--set urdf_dynamics=false on a URDF with <dynamics>",
         ("--set", "urdf_dynamics=false"), "", exit=0,
         robot="{tmp}/arm.urdf", files={"arm.urdf": arm('damping="0.3" friction="0.7"')},
         check=_recorded(False, [0.0], [0.0]),
         kept="the run; summary.json records urdf_dynamics = false and zero damping, friction"),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them), but these, which load it:
CASES = ends_before_the_engine(
    CASES,
    but=(
        "friction-param-without-scenario",
        "friction-urdf-dynamics-recorded",
        "friction-urdf-dynamics-dropped",
    ),
)
