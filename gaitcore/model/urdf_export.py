"""A walker as URDF text, in the pivot form :func:`gaitcore.model.urdf.load_urdf` reads back.

A massless ``ground`` link holds the stance foot's pivot (a continuous joint); each link's
URDF frame is its walker frame, mapped into URDF's x–z plane by ``(x, y) ↦ (−x, 0, y)``
with joints about +y (docs/theory.md §4.6). The walker data URDF has no field for
(named points, mirror pairs and offsets, armature, gravity) go into a ``<walker>`` element,
which URDF parsers ignore. Numbers are written with ``repr`` so nothing is rounded.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

from gaitcore.model.walker import Walker


def _f(x: float) -> str:
    return repr(float(x))


def _xyz(x: float, y: float) -> str:
    return f"{_f(-x)} 0 {_f(y)}"


def to_urdf(walker: Walker) -> str:
    """URDF text of ``walker``, pivot form (:func:`gaitcore.model.urdf.load_urdf` reads it)."""
    names = {link.name for link in walker.links}
    ground = "ground"
    while ground in names:
        ground += "_"
    pivot = walker.links[0].joint_name or "stance_foot"
    out = ['<?xml version="1.0"?>', f"<robot name={quoteattr(walker.name)}>",
           f"  <link name={quoteattr(ground)}/>"]
    for link in walker.links:
        i = _f(link.inertia)
        out += [f"  <link name={quoteattr(link.name)}>", "    <inertial>",
                f'      <origin xyz="{_xyz(*link.com)}" rpy="0 0 0"/>',
                f'      <mass value="{_f(link.mass)}"/>',
                f'      <inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/>',
                "    </inertial>", "  </link>"]
    for k, link in enumerate(walker.links):
        parent = ground if k == 0 else walker.links[link.parent].name
        joint = pivot if k == 0 else (link.joint_name or link.name)
        xyz = "0 0 0" if k == 0 else _xyz(*link.joint)
        out += [f'  <joint name={quoteattr(joint)} type="continuous">',
                f'    <origin xyz="{xyz}" rpy="0 {_f(link.joint_offset)} 0"/>',
                '    <axis xyz="0 1 0"/>',
                f"    <parent link={quoteattr(parent)}/>",
                f"    <child link={quoteattr(link.name)}/>"]
        if link.torque_limit is not None:
            out.append(f'    <limit effort="{_f(link.torque_limit)}" velocity="0"/>')
        out.append("  </joint>")
    out += _walker_element(walker, pivot)
    out.append("</robot>")
    return "\n".join(out) + "\n"


def _walker_element(walker: Walker, pivot: str) -> list[str]:
    out = [f"  <walker name={quoteattr(walker.name)} gravity=\"{_f(walker.gravity)}\" "
           f"pivot={quoteattr(pivot)}>"]
    for name, (index, x, y) in walker.points.items():
        if name == "stance_foot":
            continue
        out.append(f"    <point name={quoteattr(name)} link="
                   f"{quoteattr(walker.links[index].name)} xyz=\"{_xyz(x, y)}\"/>")
    if walker.mirror is not None and walker.mirror_offset is not None:  # set together
        for i, link in enumerate(walker.links):
            out.append(f"    <mirror link={quoteattr(link.name)} image="
                       f"{quoteattr(walker.links[walker.mirror[i]].name)} "
                       f"offset=\"{_f(walker.mirror_offset[i])}\"/>")
    for k, link in enumerate(walker.links):
        if link.armature:
            joint = pivot if k == 0 else (link.joint_name or link.name)
            out.append(f"    <armature joint={quoteattr(joint)} value=\"{_f(link.armature)}\"/>")
    out.append("  </walker>")
    return out
