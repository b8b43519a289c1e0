"""A two-joint test arm: a revolute or continuous shoulder, then a prismatic slider.

The slider moves along x with a travel of ±0.2 m. Tests use it where joint kinds matter
(units, bounds per joint kind); :data:`MIXED` is a template with the shoulder's ``{first}`` type.
"""

from __future__ import annotations

MIXED = """<robot name="mixed">
<link name="base"/>
<link name="l1"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<link name="l2"><inertial><mass value="0.5"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="shoulder" type="{first}"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
<limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
<joint name="slider" type="prismatic"><parent link="l1"/><child link="l2"/>
<origin xyz="0.5 0 0"/><axis xyz="1 0 0"/>
<limit lower="-0.2" upper="0.2" effort="50" velocity="1"/></joint>
</robot>"""


def mixed_urdf(first: str = "revolute", slider: str = "slider") -> str:
    """The arm's URDF text with a ``first`` shoulder ("revolute" or "continuous") and the
    prismatic joint named ``slider``."""
    return MIXED.format(first=first).replace('name="slider"', f'name="{slider}"')
