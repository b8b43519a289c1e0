"""Robot files: broken, hostile or non-physical URDFs named on the command line."""

from __future__ import annotations

from . import Case, ends_before_the_engine

URDF_OK = """<robot name="x"><link name="a"/><link name="b"><inertial><mass value="MASS"/>
<inertia ixx="IXX" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
<joint name="j" type="revolute"><parent link="a"/><child link="CHILD"/><axis xyz="0 0 1"/>
<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""
BOMB = """<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lollollollollollollollollollol">
<!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
<!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
<!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
<!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
<!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
<!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
<!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">]>
<robot name="&lol9;"><link name="a"/></robot>"""
SMALL_ENTITY = """<?xml version="1.0"?><!DOCTYPE r [<!ENTITY n "x">]><robot name="&n;"/>"""


def urdf(mass: str = "1", ixx: str = "1", child: str = "b") -> str:
    """A one-joint URDF with the given mass, inertia and child link."""
    return URDF_OK.replace("MASS", mass).replace("IXX", ixx).replace("CHILD", child)


def bad_file(id: str, what: str, content: bytes, message: str) -> Case:
    """A case that names the file ``{tmp}/<id>.urdf`` holding ``content``."""
    name = f"{id}.urdf"
    return Case(
        id=f"urdf-{id}", what=what, args=(f"{{tmp}}/{name}", "--duration", "0.01"),
        files={name: content}, message=message, timeout=60,
    )  # fmt: skip


FIXED_ONLY = (
    b"<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='fixed'>"
    b"<parent link='a'/><child link='b'/></joint></robot>"
)

CASES = [
    bad_file("empty", "an empty file", b"", "is empty"),
    bad_file("garbage", "binary garbage", bytes(range(256)) * 4, "binary file"),
    bad_file("html", "an HTML page", b"<html><body>hi</body></html>", "root element is <html>"),
    bad_file("unclosed", "unclosed XML", b"<robot name='x'><link name='a'/>",
             "not well-formed XML"),
    bad_file("bomb", "an XML entity bomb (billion laughs)", BOMB.encode(), "entit"),
    bad_file("entity", "any XML entity declaration", SMALL_ENTITY.encode(),
             "declares XML entities"),
    bad_file("missing-link", "a joint whose child link is not defined",
             urdf(child="nope").encode(), "child link 'nope'"),
    bad_file("nan-mass", "a NaN mass", urdf(mass="nan").encode(),
             '<mass value="nan"> is not finite'),
    bad_file("negative-mass", "a negative mass", urdf(mass="-1").encode(), "mass -1 kg"),
    bad_file("zero-mass", "zero mass with a non-zero inertia", urdf(mass="0").encode(),
             "zero mass but a non-zero inertia"),
    bad_file("bad-inertia", "an inertia that violates the triangle inequality",
             urdf(ixx="5").encode(), "non-physical inertia tensor"),
    bad_file("fixed-only", "no movable joint", FIXED_ONLY, "no movable joints"),
    bad_file("floating", "a floating joint",
             urdf().replace('type="revolute"', 'type="floating"').encode(), "floating base"),
]  # fmt: skip
# The cases found before any kernel loads (the plain suite skips them): all of them.
CASES = ends_before_the_engine(CASES)
