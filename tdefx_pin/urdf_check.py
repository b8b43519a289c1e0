"""Checks of a URDF file and its joint tree, in Python, before any C++ parser sees it.

Pinocchio's URDF parser (urdfdom) prints several lines of its own for some broken files,
drops some joints silently and crashes on others. Everything here raises
:class:`~tdefx_pin.exceptions.RobotLoadError` with one line that says what is wrong and how
to fix it:

- :func:`check_input_file`, :func:`read_input_file`: a regular file (not a directory, FIFO or
  device) of bounded size, not a xacro macro file;
- :func:`check_urdf_tree`: on the parsed XML, unique names, known joint types, ASCII finite
  numbers everywhere (origins, axes, limits, inertials, dynamics, geometry, colours), non-zero
  axes, ordered limits, and a tree (one parent per link, one root, no
  loop, no joint from a link to itself);
- :func:`check_urdf_complete`: the elements and attributes a URDF must give (the robot's name,
  one known shape per visual and collision with its sizes, the bounds and limits of a
  revolute or prismatic joint, the mimic joints): the rules yourdfpy's
  ``URDF.validate`` applies, here without importing yourdfpy (trimesh and scipy, ~1 s), and
  tested to agree with it.
"""

from __future__ import annotations

import math
import os
import re
import stat
import unicodedata
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .exceptions import RobotLoadError, unknown_choice
from .wording import robot_list_hint, shipped_robot_hint

__all__ = [
    "MAX_BODY_VALUE",
    "MAX_DOF",
    "MAX_LINKS",
    "MAX_MESH_BYTES",
    "MAX_URDF_BYTES",
    "check_input_file",
    "check_urdf_complete",
    "check_urdf_tree",
    "describe_file_kind",
    "looks_like_xacro",
    "read_input_file",
    "xacro_message",
]

#: Most links accepted. The biggest robot of example-robot-data has 130; Pinocchio's parser
#: recurses once per link and overflows the stack (segfault) on a chain of a few thousand.
MAX_LINKS = 1000

#: Most joint degrees of freedom accepted (revolute, continuous, prismatic: 1; planar: 3;
#: floating: 6). Pinocchio's ``Data`` holds second-order derivative tensors of nv x nv x nv
#: numbers: about 64 nv^3 bytes each (0.5 GB at 200, 47 GB at 900), and a run makes several.
#: The biggest robot of example-robot-data has 101 (tiago_dual).
MAX_DOF = 150

#: Degrees of freedom of each joint type of a URDF.
_JOINT_DOF = {"revolute": 1, "continuous": 1, "prismatic": 1, "planar": 3, "floating": 6}

#: Largest URDF accepted [bytes]. The biggest arm of example-robot-data is ~0.1 MB; a 200 MB
#: file took 81 s and 3.6 GB in the parsers.
MAX_URDF_BYTES = 20 * 1024 * 1024

#: Largest magnitude of a number that places or weighs a body (joint and inertial origins,
#: axes, masses, inertias) [m, rad, kg, kg m^2]. Far above any arm (a 1e9 kg link, 1e9 m away)
#: and far below where M(q) overflows or a normalised axis vanishes (1e300 made the mass matrix
#: look singular: "moves no mass or inertia").
MAX_BODY_VALUE = 1e9

#: The elements of a joint and of an inertial whose numbers are bounded by MAX_BODY_VALUE.
_BODY_ELEMENTS = ("origin", "axis", "mass", "inertia")
#: Single attributes bounded so, (element, attribute): a mimic offset places the follower's
#: link [m, rad] (q_mimic = multiplier · q_leader + offset: 1e300 left no digit of q_leader).
_BODY_ATTRIBUTES = (("mimic", "offset"),)

#: Largest mesh, texture or material file the viewer reads [bytes]. The biggest mesh of
#: example-robot-data is 29 MB; a 1.5 GB (sparse) STL was read whole (1.8 GB, 25 s).
MAX_MESH_BYTES = 100 * 1024 * 1024

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
_MOVING = ("revolute", "continuous", "prismatic")
_XACRO_NS = "http://www.ros.org/wiki/xacro"

#: A plain ASCII decimal number, as urdfdom reads it (no "1_0", no other scripts' digits).
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:nan|inf|infinity)",
                     re.IGNORECASE | re.ASCII)  # fmt: skip

#: Numeric attributes per element: attribute -> how many numbers it holds.
_JOINT_NUMBERS: dict[str, dict[str, int]] = {
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "limit": {"lower": 1, "upper": 1, "effort": 1, "velocity": 1},
    "dynamics": {"damping": 1, "friction": 1},
    "mimic": {"multiplier": 1, "offset": 1},
    "safety_controller": {
        "soft_lower_limit": 1, "soft_upper_limit": 1, "k_position": 1, "k_velocity": 1,
    },
    "calibration": {"rising": 1, "falling": 1},
}  # fmt: skip
_INERTIAL_NUMBERS: dict[str, dict[str, int]] = {
    "origin": {"xyz": 3, "rpy": 3},
    "mass": {"value": 1},
    "inertia": {k: 1 for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
}
_SHAPE_NUMBERS: dict[str, dict[str, int]] = {
    "origin": {"xyz": 3, "rpy": 3},
    "geometry/box": {"size": 3},
    "geometry/cylinder": {"radius": 1, "length": 1},
    "geometry/capsule": {"radius": 1, "length": 1},
    "geometry/sphere": {"radius": 1},
    "geometry/mesh": {"scale": 3},
    "material/color": {"rgba": 4},
}


def describe_file_kind(path: Path) -> str:
    """What ``path`` is, in words: "a directory", "a FIFO (named pipe)", ... or "missing"."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return "missing"
    kinds = (
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((text for test, text in kinds if test(mode)), "not a regular file")


def looks_like_xacro(path: Path) -> bool:
    """True for a xacro macro file by its name (``robot.xacro``, ``robot.urdf.xacro``)."""
    return path.suffix.lower() == ".xacro"


def xacro_message(path: Path, what: str = "is a xacro macro file") -> str:
    """The message for a xacro file: run xacro first, with the command."""
    stem = path.name.removesuffix(".xacro").removesuffix(".XACRO").removesuffix(".urdf")
    out = f"{stem}.urdf" if path.suffix.lower() == ".xacro" else f"{stem}.expanded.urdf"
    return (
        f"{path} {what}, not a plain URDF: run xacro first "
        f"(xacro {path.name} > {out}) and give the .urdf it writes"
    )


def _missing_hint(path: Path, what: str) -> str:
    """What to give instead of the missing ``path``: a shipped robot of that name runs by name."""
    if what != "URDF file":
        return "Reinstall the package that provides it"
    from .packaged import packaged_robots

    stem = path.name.removesuffix(".urdf")
    if stem in packaged_robots():  # e.g. a checkout's robots/two_link.urdf, run from elsewhere
        hint = shipped_robot_hint(stem)
        return f"{stem} ships with the package and loads by name anywhere: {hint}"
    return f"Give a path to a .urdf file or an example-robot-data name ({robot_list_hint()})"


def check_input_file(path: Path, what: str = "URDF file", limit: int = MAX_URDF_BYTES) -> None:
    """Check that ``path`` is a regular file of at most ``limit`` bytes, and no xacro file.

    Args:
        path: The file named by the user (or resolved from a robot name).
        what: What the file should be, for the message (e.g. ``"URDF file"``).
        limit: Largest accepted size [bytes].

    Raises:
        RobotLoadError: Missing, not a regular file, too large, or a ``.xacro`` file.
    """
    kind = describe_file_kind(path)
    if kind == "missing":
        raise RobotLoadError(f"{what} {str(path)!r} does not exist. {_missing_hint(path, what)}")
    if kind != "a regular file":
        hint = "; give the .urdf file inside it" if kind == "a directory" else ""
        raise RobotLoadError(f"{str(path)!r} is {kind}, not a {what}{hint}")
    if looks_like_xacro(path):
        raise RobotLoadError(xacro_message(path))
    size = path.stat().st_size
    if size > limit:
        raise RobotLoadError(
            f"{path} is {_above(size, limit)} MB; a {what} may be at most "
            f"{limit / 2**20:.0f} MB (arms are well under 1 MB: is this the right file?)"
        )


def _above(size: int, limit: int) -> str:
    """``size`` [bytes] in MB (2^20 bytes) with the decimals that show it above ``limit``."""
    digits = next((d for d in range(1, 7) if round(size / 2**20, d) > limit / 2**20), 7)
    return f"{size / 2**20:.{digits}f}"


def read_input_file(path: Path, what: str = "URDF file", limit: int = MAX_URDF_BYTES) -> bytes:
    """Read a file checked by :func:`check_input_file`, never more than ``limit`` bytes.

    The file is opened without blocking and checked again on the open descriptor, so a file
    swapped for a FIFO or grown after the first check cannot block or exhaust memory.

    Raises:
        RobotLoadError: As :func:`check_input_file`, or the file cannot be read.
    """
    check_input_file(path, what, limit)
    try:
        with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise RobotLoadError(f"{str(path)!r} is {describe_file_kind(path)}, not a {what}")
            data = f.read(limit + 1)
    except OSError as exc:
        raise RobotLoadError(f"cannot read {path}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise RobotLoadError(f"{path} grew past {limit / 2**20:.0f} MB while being read")
    return data


def check_urdf_tree(root: Any, path: Path) -> None:
    """Check a parsed URDF (the lxml ``<robot>`` element) before a C++ parser reads it.

    Args:
        root: The ``<robot>`` element (``lxml.etree._Element``).
        path: The file, for messages.

    Raises:
        RobotLoadError: The first problem found, in one line.
    """
    _check_no_xacro_elements(root, path)
    n_links = len(root.findall("link"))
    if n_links > MAX_LINKS:
        raise RobotLoadError(
            f"{path} has {n_links} links; at most {MAX_LINKS} are supported (the largest robot "
            "of example-robot-data has 130): is this the right file?"
        )
    _check_dof(root, path)
    links = _names(root, "link", path)
    _names(root, "joint", path)
    for joint in root.findall("joint"):
        _check_joint(joint, path)
    for link in root.findall("link"):
        _check_link_numbers(link, path)
    for material in root.findall("material"):
        _check_numbers(material, {"color": {"rgba": 4}}, f"material {material.get('name')!r}", path)
    _check_tree(root, links, path)


def _check_dof(root: Any, path: Path) -> None:
    """Refuse a robot whose model would not fit in memory (see :data:`MAX_DOF`)."""
    dof = sum(_JOINT_DOF.get(str(j.get("type")), 0) for j in root.findall("joint"))
    if dof > MAX_DOF:
        need = 64 * dof**3 / 1e9
        raise RobotLoadError(
            f"{path} has {dof} joint degrees of freedom; at most {MAX_DOF} are supported "
            f"(Pinocchio's model data grows as their cube: ~{need:.2g} GB each for this one; "
            "the largest robot of example-robot-data has 101): is this the right file?"
        )


#: The shapes a ``<geometry>`` may hold, and the attributes each must give.
_SHAPES: dict[str, tuple[str, ...]] = {
    "box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",),
    "mesh": ("filename",),  # (yourdfpy lets it pass; Pinocchio's parser then prints 4 lines)
}  # fmt: skip


def check_urdf_complete(root: Any, path: Path) -> dict[str, str]:
    """Check that a URDF gives what a reader needs; run after :func:`check_urdf_tree`.

    The robot has a name; every ``<visual>`` and ``<collision>`` has a ``<geometry>`` whose
    first element is a box (``size``), cylinder (``radius``, ``length``), sphere (``radius``)
    or mesh (``filename``); a revolute or prismatic joint's ``<limit>`` gives ``lower`` and
    ``upper``; every ``<limit>`` gives ``effort`` and ``velocity``.

    Args:
        root: The ``<robot>`` element (``lxml.etree._Element``), checked by
            :func:`check_urdf_tree`.
        path: The file, for messages.

    Returns:
        The mimic joints: ``{joint: joint it mimics}``, in file order.

    Raises:
        RobotLoadError: The first element or attribute missing, in one line.
    """
    if not root.get("name"):
        raise RobotLoadError(f'{path}: the <robot> element has no name; give it one '
                             '(<robot name="my_arm">)')  # fmt: skip
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for shape in link.findall(tag):
                _check_geometry(shape, f"a {tag} of link {link.get('name')!r}", path)
    mimic: dict[str, str] = {}
    for joint in root.findall("joint"):
        name, kind = joint.get("name"), joint.get("type")
        _check_limit_given(joint, name, kind, path)
        for follows in joint.findall("mimic"):
            # the joint it follows may be missing (example-robot-data's alex_psyonic_hands):
            # tdefx_pin.mimic refuses it later unless it is locked, which needs no leader
            mimic[str(name)] = str(follows.get("joint") or "")
    return mimic


def _check_geometry(shape: Any, what: str, path: Path) -> None:
    geometry = shape.find("geometry")
    children = [] if geometry is None else [c for c in geometry if isinstance(c.tag, str)]
    known = ", ".join(f"<{s}>" for s in _SHAPES)
    if not children or children[0].tag not in _SHAPES:
        found = f"<{children[0].tag}>" if children else "nothing"
        raise RobotLoadError(
            f"{path}: {what} has no <geometry> with a shape ({found} found); give one of {known}"
        )
    for attr in _SHAPES[children[0].tag]:
        if children[0].get(attr) is None:
            raise RobotLoadError(
                f'{path}: {what} has a <{children[0].tag}> without {attr}="..."; give it'
            )


def _check_limit_given(joint: Any, name: str, kind: str, path: Path) -> None:
    bounded = kind in ("revolute", "prismatic")
    keys = ("lower", "upper", "effort", "velocity") if bounded else ("effort", "velocity")
    give = "lower, upper [rad or m], effort" if bounded else "effort"
    for limit in joint.findall("limit"):
        missing = [k for k in keys if limit.get(k) is None]
        if missing:
            raise RobotLoadError(
                f"{path}: the <limit> of {kind} joint {name!r} has no {' or '.join(missing)}; "
                f"give {give} [N m or N] and velocity [rad/s or m/s]"
            )


def _check_no_xacro_elements(root: Any, path: Path) -> None:
    """Refuse xacro elements (``<xacro:macro>``, ...); a declared namespace alone is fine."""
    if any(isinstance(e.tag, str) and e.tag.startswith(f"{{{_XACRO_NS}}}") for e in root.iter()):
        raise RobotLoadError(xacro_message(path, "holds xacro macros"))


def _names(root: Any, tag: str, path: Path) -> list[str]:
    """The names of the ``<tag>`` children of ``root``, checked present and unique."""
    names: dict[str, None] = {}  # ordered, O(1) membership
    for element in root.findall(tag):
        name = element.get("name")
        if not name:
            raise RobotLoadError(f"{path}: a <{tag}> has no name; give every {tag} a unique name")
        if name in names:
            raise RobotLoadError(
                f"{path}: two {tag}s are named {name!r}; {tag} names must be unique: rename one"
            )
        _check_printable(name, tag, path)
        names[name] = None
    return list(names)


def _check_printable(name: str, tag: str, path: Path) -> None:
    """Refuse a name with a character that breaks or reorders a line of text when printed.

    Control characters (a newline splits a log line), format characters (the bidirectional
    overrides U+202A..U+202E and isolates U+2066..U+2069 reverse what follows them, zero-width
    characters hide) and line or paragraph separators. The name is shown escaped (``repr``).
    """
    for ch in name:
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp"):
            raise RobotLoadError(
                f"{path}: the {tag} named {name!r} holds the character U+{ord(ch):04X} "
                f"({unicodedata.name(ch, 'a control character')}), which splits or reorders "
                f"lines of text where the name is printed; rename the {tag} with printable "
                "characters"
            )


def _check_joint(joint: Any, path: Path) -> None:
    """Type, numbers, axis and limits of one ``<joint>``."""
    name = joint.get("name")
    kind = joint.get("type")
    if kind not in JOINT_TYPES:
        raise RobotLoadError(f"{path}: " + unknown_choice(f"type of joint {name!r}", str(kind),
                                                          JOINT_TYPES))  # fmt: skip
    _check_numbers(joint, _JOINT_NUMBERS, f"joint {name!r}", path, bounded=True)
    for role in ("parent", "child"):
        elements = joint.findall(role)
        if len(elements) != 1 or not elements[0].get("link"):
            raise RobotLoadError(
                f'{path}: joint {name!r} needs exactly one <{role} link="..."/> element'
            )
    if kind not in _MOVING:
        return
    axis = joint.find("axis")
    xyz = _floats(axis.get("xyz", "1 0 0")) if axis is not None else [1.0, 0.0, 0.0]
    if math.hypot(*xyz) < 1e-9:
        raise RobotLoadError(
            f"{path}: joint {name!r} has axis {' '.join(f'{v:g}' for v in xyz)}, which gives no "
            'direction; give a non-zero axis such as xyz="0 0 1"'
        )
    _check_limit(joint, name, kind, path)


def _check_limit(joint: Any, name: str, kind: str, path: Path) -> None:
    limit = joint.find("limit")
    if limit is None:
        if kind == "continuous":
            return
        raise RobotLoadError(
            f"{path}: {kind} joint {name!r} has no <limit>; give lower, upper [rad or m], "
            "effort [N m or N] and velocity [rad/s or m/s] (or make it continuous)"
        )
    for key in ("effort", "velocity"):
        if limit.get(key) is not None and _floats(limit.get(key), single=True)[0] < 0:
            raise RobotLoadError(
                f"{path}: joint {name!r} has a negative {key} limit {limit.get(key)}; give a "
                "value >= 0"
            )
    if kind == "continuous":
        return
    lower, upper = (_floats(limit.get(k, "0"), single=True)[0] for k in ("lower", "upper"))
    if lower > upper:
        raise RobotLoadError(
            f"{path}: joint {name!r} has lower limit {lower:g} > upper limit {upper:g}; "
            "swap them (lower <= upper)"
        )


def _check_link_numbers(link: Any, path: Path) -> None:
    what = f"link {link.get('name')!r}"
    for inertial in link.findall("inertial"):
        _check_numbers(inertial, _INERTIAL_NUMBERS, f"the inertial of {what}", path,
                       bounded=True)  # fmt: skip
    for tag in ("visual", "collision"):
        for shape in link.findall(tag):
            _check_numbers(shape, _SHAPE_NUMBERS, f"a {tag} of {what}", path)


def _check_numbers(parent: Any, table: dict[str, dict[str, int]], what: str, path: Path,
                   bounded: bool = False) -> None:  # fmt: skip
    """Every numeric attribute of ``table`` under ``parent``: ASCII numbers, finite, counted.

    ``bounded``: the numbers of :data:`_BODY_ELEMENTS` and :data:`_BODY_ATTRIBUTES` must also
    be at most :data:`MAX_BODY_VALUE` in magnitude.
    """
    for sub, attributes in table.items():
        for element in parent.findall(sub):
            for attr, count in attributes.items():
                text = element.get(attr)
                if text is None:
                    continue
                if "${" in text or "$(" in text:
                    raise RobotLoadError(xacro_message(path, "holds xacro expressions"))
                where = f'{path}: {what} <{sub.rsplit("/", 1)[-1]} {attr}="{text}">'
                try:
                    values = _floats(text, single=count == 1)
                except ValueError:
                    raise RobotLoadError(f"{where} is not a number list; give {count} plain "
                                         "decimal number(s) separated by spaces (no white space "
                                         "after a lone number)") from None  # fmt: skip
                if len(values) != count:
                    raise RobotLoadError(f"{where} holds {len(values)} number(s), expected {count}")
                if not all(math.isfinite(v) for v in values):
                    raise RobotLoadError(f"{where} is not finite; give finite numbers")
                body = sub in _BODY_ELEMENTS or (sub, attr) in _BODY_ATTRIBUTES
                if bounded and body and max(map(abs, values)) > MAX_BODY_VALUE:
                    raise RobotLoadError(
                        f"{where} is out of range: the numbers that place and weigh a body are "
                        f"at most {MAX_BODY_VALUE:g} in magnitude (m, rad, kg, kg m^2); is "
                        "the unit right?"
                    )


#: What C++'s ``istream >> double`` skips before a number (``isspace``).
_SPACE = " \t\n\v\f\r"


def _floats(text: str, single: bool = False) -> list[float]:
    """Read a URDF number (``single``) or number list as urdfdom does; only plain ASCII decimals.

    urdfdom reads one number with ``istream >> double`` and requires the stream to end there:
    white space before the number is skipped, after it (``"0.1 "``) refused. A list it splits at
    single spaces only, dropping empty pieces, and reads each piece so (a tab inside a list is
    no separator). Refusing exactly that here keeps this check from passing a file Pinocchio's
    parser refuses, or reads without the element (urdfdom drops an inertial or a visual whose
    number it cannot read, after printing an error). nan and inf parse (as ``float``), to be
    refused as not finite by the caller.

    Raises:
        ValueError: A number urdfdom would not read.
    """
    parts = [text] if single else [p for p in text.split(" ") if p]
    numbers = [p.lstrip(_SPACE) for p in parts]
    if not all(_NUMBER.fullmatch(p) for p in numbers):
        raise ValueError(text)
    return [float(p) for p in numbers]


def _check_tree(root: Any, links: list[str], path: Path) -> None:
    """One parent per link, no joint from a link to itself, one root, every link reachable."""
    parent_of: dict[str, tuple[str, str]] = {}  # child link -> (joint, parent link)
    declared = set(links)
    for joint in root.findall("joint"):
        name = joint.get("name")
        parent, child = joint.find("parent").get("link"), joint.find("child").get("link")
        for role, link in (("parent", parent), ("child", child)):
            if link not in declared:
                raise RobotLoadError(
                    f"{path}: joint {name!r} has {role} link {link!r}, which the file does not "
                    "declare; add the <link> or fix the name"
                )
        if parent == child:
            raise RobotLoadError(f"{path}: joint {name!r} connects link {child!r} to itself; "
                                 "give it a different parent or child link")  # fmt: skip
        if child in parent_of:
            raise RobotLoadError(
                f"{path}: link {child!r} is the child of two joints ({parent_of[child][0]!r} and "
                f"{name!r}); a URDF is a tree (one parent joint per link, no closed loops): "
                "remove one of them"
            )
        parent_of[child] = (name, parent)
    roots = [link for link in links if link not in parent_of]
    if len(roots) > 1:
        raise RobotLoadError(
            f"{path}: {len(roots)} root links ({_listing(roots)}); every link but the base must "
            "hang from a joint: connect them with joints or remove the extra ones"
        )
    loop = _find_loop(parent_of, links)
    if loop:
        raise RobotLoadError(
            f"{path}: the joints form a closed loop ({' -> '.join(loop)}); a URDF is a tree: "
            "remove one joint of the loop"
        )


def _find_loop(parent_of: dict[str, tuple[str, str]], links: Iterable[str]) -> list[str]:
    """A loop of links when walking up parent joints (each link has at most one parent)."""
    done: set[str] = set()
    for start in links:
        seen: dict[str, None] = {}  # the walk from start, in order
        link = start
        while link in parent_of and link not in done:
            if link in seen:
                walk = list(seen)
                return [*walk[walk.index(link) :], link]
            seen[link] = None
            link = parent_of[link][1]
        done.update(seen)
    return []


def _listing(names: list[str], at_most: int = 4) -> str:
    shown = ", ".join(repr(n) for n in names[:at_most])
    return shown if len(names) <= at_most else f"{shown}, ... ({len(names)} in all)"
