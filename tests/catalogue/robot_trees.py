"""Robot trees and names: malformed joint trees, bad numbers, xacro, odd paths, shadowed names."""

from __future__ import annotations

import os
from pathlib import Path

from . import Case, Outcome, ends_before_the_engine, run_command

LINK = (
    '<link name="{name}"><inertial><origin xyz="0 0 0.1" rpy="0 0 0"/><mass value="1"/>'
    '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>'
)
JOINT = (
    '<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    '<origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>'
    '<limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="1"/>{extra}</joint>'
)


def joint(name: str, parent: str, child: str, **kw: str) -> str:
    """One joint; keywords override kind, xyz, axis, lower, upper, effort, extra."""
    values = {"kind": "revolute", "xyz": "0 0 0.2", "axis": "0 0 1", "lower": "-1",
              "upper": "1", "effort": "10", "extra": ""} | kw  # fmt: skip
    return JOINT.format(name=name, parent=parent, child=child, **values)


def robot(links: str, joints: list[str], base: str = '<link name="base"/>') -> bytes:
    """A URDF with a massless ``base``, the given (massive) links and joints."""
    body = "".join(LINK.format(name=n) for n in links.split())
    return f'<robot name="t">{base}{body}{"".join(joints)}</robot>'.encode()


def deep_chain(n: int, kind: str = "revolute") -> bytes:
    """A URDF chain ``l0 -> l1 -> ... -> ln`` of ``n`` joints ``j1..jn`` of type ``kind``, each
    link 10 g, 1 cm on from the one before (a long, light arm for the size limits)."""
    parts = ['<?xml version="1.0"?><robot name="deep"><link name="l0"/>']
    for i in range(1, n + 1):
        parts.append(
            f'<joint name="j{i}" type="{kind}"><parent link="l{i - 1}"/><child link="l{i}"/>'
            '<origin xyz="0.01 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-3" upper="3" effort="10" velocity="10"/></joint>'
            f'<link name="l{i}"><inertial><mass value="0.01"/><inertia ixx="1e-5" ixy="0" '
            'ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>'
        )
    return ("".join(parts) + "</robot>").encode()


def chain(**kw: str) -> bytes:
    """base -> a -> b, both joints revolute; keywords change the second joint."""
    return robot("a b", [joint("j1", "base", "a"), joint("j2", "a", "b", **kw)])


def tree(id: str, what: str, content: bytes, message: str, program: str = "tdefx-sim") -> Case:
    """A case that names the file ``{tmp}/<id>.urdf`` holding ``content``."""
    extra = (
        ("--out", "{tmp}/sw", "--dry-run") if program == "tdefx-sweep" else ("--duration", "0.01")
    )
    return Case(
        id=f"tree-{id}", what=what, args=(f"{{tmp}}/{id}.urdf", *extra), program=program,
        files={f"{id}.urdf": content}, message=message, timeout=60,
    )  # fmt: skip


def _no_entry(name: str):
    def check(tmp: Path) -> None:
        assert not (tmp / name).exists(), f"{name}/ was created although the robot did not load"

    return check


def _ran_into(name: str):
    def check(tmp: Path) -> None:
        assert (tmp / name / "summary.json").is_file(), f"no {name}/summary.json"

    return check


def _with_fifo(case: Case, tmp: Path) -> Outcome:
    os.mkfifo(tmp / "arm.urdf")
    return run_command(case, tmp)


def _with_dir(case: Case, tmp: Path) -> Outcome:
    (tmp / "ur5").mkdir()
    return run_command(case, tmp)


def _with_file(case: Case, tmp: Path) -> Outcome:
    (tmp / "ur5").write_bytes(b"")  # e.g. left by `tdefx-sim ur5 > ur5`
    return run_command(case, tmp)


TWO_PARENTS = robot("a b c", [joint("j1", "base", "a"), joint("j2", "a", "b"),
                              joint("j3", "c", "b"), joint("j4", "base", "c")])  # fmt: skip
LOOP = robot("a b c", [joint("j1", "base", "a"), joint("j2", "b", "c"), joint("j3", "c", "b")])
TWO_ROOTS = robot(
    "a b",
    [joint("j1", "base", "a"), joint("j2", "r2", "b")],
    base='<link name="base"/><link name="r2"/>',
)
DUP_LINK = robot("a a", [joint("j1", "base", "a")])
DUP_JOINT = robot("a b", [joint("j1", "base", "a"), joint("j1", "a", "b")])
XACRO = b"""<robot name="t" xmlns:xacro="http://www.ros.org/wiki/xacro">
<xacro:property name="len" value="0.2"/><link name="base"/></robot>"""
UNDECLARED_XACRO = b'<robot name="t"><xacro:include filename="arm.xacro"/></robot>'
#: 4000 links in a chain: Pinocchio's recursive parser overflows its stack (segfault) on it.
DEEP = robot(
    " ".join(f"l{i}" for i in range(1, 4001)),
    [
        joint(f"j{i}", f"l{i - 1}" if i > 1 else "base", f"l{i}", kind="fixed")
        for i in range(1, 4001)
    ],
)
BIG = b"<robot name='t'>" + b"<!-- padding -->" * (21 * 2**20 // 16) + b"</robot>"

CASES = [
    tree("two-parents", "a link with two parent joints (a closed kinematic loop)", TWO_PARENTS,
         "link 'b' is the child of two joints ('j2' and 'j3')"),
    tree("two-parents-sweep", "a link with two parents, given to tdefx-sweep", TWO_PARENTS,
         "is the child of two joints", program="tdefx-sweep"),
    tree("loop", "joints forming a loop b -> c -> b beside the base", LOOP, "closed loop"),
    tree("two-roots", "two root links", TWO_ROOTS, "2 root links ('base', 'r2')"),
    tree("dup-link", "two links with one name", DUP_LINK, "two links are named 'a'"),
    tree("dup-joint", "two joints with one name", DUP_JOINT, "two joints are named 'j1'"),
    tree("self-joint", "a joint whose parent is its child", robot("a", [
         joint("j1", "base", "a"), joint("j2", "a", "a")]), "connects link 'a' to itself"),
    tree("unknown-type", "an unknown joint type", chain(kind="hinge"),
         "unknown type of joint 'j2' 'hinge'"),
    tree("nan-axis", "NaN in an axis", chain(axis="nan 0 1"), 'axis xyz="nan 0 1"> is not finite'),
    tree("nan-origin", "NaN in a joint origin", chain(xyz="0 nan 0"), "is not finite"),
    tree("inf-limit", "an infinite joint limit", chain(upper="inf"), 'upper="inf"> is not finite'),
    tree("nan-inertia", "NaN in an inertia tensor",
         chain().replace(b'ixy="0"', b'ixy="nan"', 1), 'ixy="nan"> is not finite'),
    tree("nan-inertial-origin", "NaN in an inertial origin",
         chain().replace(b'xyz="0 0 0.1"', b'xyz="0 0 nan"', 1), "the inertial of link 'a'"),
    tree("nan-damping", "NaN joint damping",
         chain(extra='<dynamics damping="nan" friction="0"/>'), 'damping="nan"> is not finite'),
    tree("text-number", "a word where a number belongs", chain(lower="abc"), "is not a number"),
    tree("fullwidth-number", "a number in full-width digits", chain(upper="\uff11"),
         "is not a number"),
    tree("short-vector", "an axis with two numbers", chain(axis="0 1"), "holds 2 number(s)"),
    tree("zero-axis", "an axis 0 0 0", chain(axis="0 0 0"), "has axis 0 0 0"),
    tree("crossed-limits", "lower limit above the upper limit", chain(lower="2", upper="1"),
         "lower limit 2 > upper limit 1"),
    tree("no-limit", "a revolute joint without <limit>",
         chain().replace(b'<limit lower="-1" upper="1" effort="10" velocity="1"/></joint></robot>',
                         b"</joint></robot>"), "revolute joint 'j2' has no <limit>"),
    tree("negative-effort", "a negative effort limit", chain(effort="-5"),
         "negative effort limit"),
    tree("xacro-elements", "a .urdf holding xacro macros", XACRO, "run xacro first"),
    tree("xacro-expression", "a .urdf with a xacro expression as a number",
         chain(lower="${-pi/2}"), "holds xacro expressions"),
    tree("xacro-undeclared", "a .urdf using xacro: without the namespace", UNDECLARED_XACRO,
         "run xacro first"),
    Case(id="tree-xacro-file", what="a .xacro file", args=("{tmp}/arm.urdf.xacro",),
         files={"arm.urdf.xacro": XACRO}, message="run xacro first (xacro arm.urdf.xacro > "
         "arm.urdf)"),
    tree("deep-chain", "a chain of 4000 links (Pinocchio's parser segfaults on it)", DEEP,
         "has 4001 links; at most 1000 are supported"),
    Case(id="tree-too-big", what="a 21 MB URDF", args=("{tmp}/big.urdf",),
         files={"big.urdf": BIG}, message="may be at most 20 MB", timeout=30),
    Case(id="path-directory", what="a directory named as the robot", args=("{tmp}",),
         message="is a directory, not a URDF file"),
    Case(id="path-fifo", what="a FIFO named as the URDF (would block a reader)",
         args=("{tmp}/arm.urdf",), driver=_with_fifo, message="is a FIFO (named pipe)",
         timeout=30),
    Case(id="path-device", what="a device named as the URDF", args=("/dev/zero",),
         message="'/dev/zero' is a character device", timeout=30),
    Case(id="name-out-same-name", what="`tdefx-sim ur5 --out ur5`: --out named like the robot",
         args=("ur5", "--out", "ur5", "--duration", "0.01", "--quiet"), exit=0,
         check=_ran_into("ur5"), kept="the run, in ur5/"),
    Case(id="name-beside-dir", what="a robot name with a folder of that name in the current "
         "directory", args=("ur5", "--duration", "0.01", "--quiet"), driver=_with_dir, exit=0,
         kept="the run (the folder is not read as a URDF)"),
    Case(id="name-beside-file", what="a robot name with a file of that name in the current "
         "directory", args=("ur5", "--duration", "0.01"), driver=_with_file, exit=0,
         message="not the file ./ur5", kept="the run of example-robot-data's ur5, with a warning"),
    Case(id="out-after-bad-name", what="an unknown robot name with --out",
         args=("ur55", "--out", "res"), message="Did you mean 'ur5'", check=_no_entry("res"),
         kept="nothing: --out is not created"),
    Case(id="out-after-bad-urdf", what="a broken URDF with --out",
         args=("{tmp}/loop.urdf", "--out", "{tmp}/res"), files={"loop.urdf": LOOP},
         message="closed loop", check=_no_entry("res"), kept="nothing: --out is not created"),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them), but these, which load it:
CASES = ends_before_the_engine(
    CASES,
    but=("name-out-same-name",),
)
