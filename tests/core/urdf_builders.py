"""Small URDF texts built in tests: planar serial fingers of uniform rods (documents 000 and 002)."""

from __future__ import annotations


def planar_finger(lengths, masses, *, effort: float = 1.0) -> str:
    """A planar serial finger in the x-y plane, joints about z, each link a uniform thin rod along x.

    Rod inertia about its centre, perpendicular axes: m l^2 / 12 (document 000's uniform-rod model).
    """
    links = ['<link name="base"/>']
    joints = []
    parent, x = "base", 0.0
    for i, (length, mass) in enumerate(zip(lengths, masses, strict=True)):
        izz = mass * length**2 / 12.0
        links.append(
            f'<link name="l{i}"><inertial><origin xyz="{length / 2} 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="1e-9" ixy="0" ixz="0" iyy="{izz}" iyz="0" izz="{izz}"/></inertial>'
            f'<collision><origin xyz="{length / 2} 0 0" rpy="0 1.5707963267948966 0"/>'
            f'<geometry><cylinder radius="0.005" length="{length}"/></geometry></collision></link>'
        )
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
            f'<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/>'
            f'<limit lower="-3.1" upper="3.1" effort="{effort}" velocity="1"/></joint>'
        )
        parent, x = f"l{i}", length
    links.append('<link name="tip"/>')
    joints.append(
        f'<joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="{x} 0 0"/></joint>'
    )
    return '<robot name="planar">' + "".join(links + joints) + "</robot>"


def dh_finger(a, alpha, lower, upper, *, name: str = "dh") -> str:
    """A serial finger from standard D-H rows T_i = Rz(theta_i) Tx(a_i) Rx(alpha_i) (d_i = 0).

    Link `f{i}` is D-H frame i (frame 0 = `base`); joint `j{i}` turns about z of frame i; `tip` = last frame.
    """
    body = ['<link name="base"/>']
    parent = "base"
    for i, (ai, al) in enumerate(zip(a, alpha, strict=True)):
        body.append(
            f'<link name="r{i}"><inertial><origin xyz="{ai / 2} 0 0"/><mass value="0.02"/>'
            f'<inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>'
        )
        body.append(f'<link name="f{i + 1}"/>')
        body.append(
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="r{i}"/><axis xyz="0 0 1"/>'
            f'<limit lower="{lower[i]}" upper="{upper[i]}" effort="1" velocity="1"/></joint>'
        )
        body.append(
            f'<joint name="d{i}" type="fixed"><parent link="r{i}"/><child link="f{i + 1}"/>'
            f'<origin xyz="{ai} 0 0" rpy="{al} 0 0"/></joint>'
        )
        parent = f"f{i + 1}"
    return f'<robot name="{name}">' + "".join(body) + "</robot>"
