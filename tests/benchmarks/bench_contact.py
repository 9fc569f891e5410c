"""Contact detection on the 20-DOF hand: a sphere, and a 2,000-face mesh through its convex hull.

Run: python -m tests.benchmarks.bench_contact
"""

from __future__ import annotations

import trimesh

from app.core.contact import detect_contacts
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.objects import mesh_object, pose_from, primitive
from app.core.plan import GraspRequest, plan_grasp
from tests.benchmarks.common import print_table, time_call


def main() -> None:
    hand = get_hand("dhmn5")
    entry = hand.metadata["grasp_presets"][0]
    q_open = hand.q_from_names(entry["open_q"])
    pose = pose_from(entry["xyz"], entry["quat_wxyz"])
    radius = 0.035
    sphere = primitive("sphere", (radius,), mass=0.05, pose=pose)
    mesh = trimesh.creation.uv_sphere(radius=radius, count=[22, 24])  # 1,920 faces
    blob = mesh_object(mesh, mass=0.05, pose=pose)
    q = plan_grasp(GraspRequest(hand=hand, q=q_open, close=True, obj=sphere, quality=False)).q
    kin = kinematics(hand, q)
    rows = []
    for name, obj in (("sphere", sphere), (f"mesh, {len(mesh.faces)} faces (convex hull)", blob)):
        n = len(detect_contacts(kin, obj))
        t = time_call(lambda obj=obj: detect_contacts(kin, obj), repeats=2000, warmup=50)
        rows.append([name, len(hand.collisions), n, f"{t.median * 1e3:.3f}", f"{t.p99 * 1e3:.3f}"])
    print_table(
        ["object", "hand shapes", "contacts", "median ms", "p99 ms"],
        rows,
        title="contact detection, dhmn5 (20 DOF) closed on the object, median of 2000 calls",
    )


if __name__ == "__main__":
    main()
