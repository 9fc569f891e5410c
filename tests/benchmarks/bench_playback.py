"""The Simulate tab's playback, server side: frames streamed to a tab while a finished run plays at 1×.

A real viser server, a real `Session` + `ClientView`, and a headless websocket client that receives (and drops)
everything a browser would (tests/workbench/headless.py), so each frame's drawing is serialised and sent. Per
hand: run the tab's default (document) drive, let it play through once, and report the server CPU time per
frame (the playback thread's `thread_time`: interpolation, kinematics, every node update) and the frames per
second the clock achieved. Targets (issue 14): ≤ 5 ms CPU per frame, ≥ 30 fps (the clock asks for 30).

Run: python -m tests.benchmarks.bench_playback
"""

from __future__ import annotations

import statistics
import time

from app.core import library
from app.workbench.playback import FPS
from app.workbench.session import Session
from app.workbench.view import ClientView
from tests.benchmarks.common import print_table
from tests.workbench.headless import headless_client

# hand, s simulated, the Gravity menu (dhmn5's bottle, unsupported by its open hand, would fall before the
# fingers close: gravity comes once they have), the controller (closed loop: the pads coloured, the bar panel and
# the phase redrawn every frame; the bottle held until a lift at 2 s)
CASES = (
    ("quad4", 3.0, "on from the start", None),
    ("tri9", 1.5, "on from the start", None),
    ("dhmn5", 1.5, "on once the hand has closed", None),
    ("dhmn5", 3.0, "on from the start", "CFFCA (document 004)"),
)
LIFT_AT = 2.0  # s, closed-loop cases
BUDGET_CPU_MS, TARGET_FPS = 5.0, 30.0


def measure(hand_id: str, duration: float, gravity: str, controller: str | None) -> list[object]:
    with headless_client(timeout_s=60.0) as (_, client):
        view = ClientView(client, [e.id for e in library.list_hands()], hand_id)
        session = Session(client.client_id, library, view)
        try:
            session.request_update()
            session.worker.wait_idle(120.0)
            view.panels.simulate.duration.value = duration  # type: ignore[misc]  # viser's setter
            view.panels.simulate.gravity.value = gravity  # type: ignore[misc]
            if controller is not None:
                view.panels.simulate.controller.value = controller  # type: ignore[misc]
                view.panels.simulate.lift.value = True  # type: ignore[misc]
                view.panels.simulate.lift_at.value = LIFT_AT  # type: ignore[misc]
            session.request_action("simulate")
            session.sim_worker.wait_idle(120.0)
            run = view.simulation.run
            assert run is not None and run.track is not None, view.panels.simulate.message.content
            player = view.simulation.playback
            deadline = time.monotonic() + duration + 10.0
            while player.clock.playing and time.monotonic() < deadline:
                time.sleep(0.05)
            cpu = sorted(player.cpu_s)
            median = statistics.median(cpu) * 1e3
            p99 = cpu[min(len(cpu) - 1, int(0.99 * len(cpu)))] * 1e3
            fps = player.fps
            verdict = "ok" if median <= BUDGET_CPU_MS and fps >= 0.95 * TARGET_FPS else "MISSED"
            contacts = int(run.track.contact_start[-1] / max(len(run.track.t), 1))
            run_s = f"{duration:g}" + ("" if gravity == "on from the start" else ", g once closed")
            if controller is not None:
                assert view.simulation.pads is not None, "a closed-loop run colours the pads"
                run_s += f", {controller.split()[0]}, pads on, lift {LIFT_AT:g}"
            return [hand_id, run_s, len(cpu), contacts, f"{median:.2f}", f"{p99:.2f}", f"{fps:.1f}", verdict]
        finally:
            view.simulation.playback.close()
            session.close()


def main() -> int:
    rows = [measure(*case) for case in CASES]
    print_table(
        ("hand", "run (s)", "frames", "contacts/sample", "CPU/frame median (ms)", "p99 (ms)", "fps", "verdict"),
        rows,
        title=f"Playback at 1× (the clock asks {FPS:g} fps; budget ≤ {BUDGET_CPU_MS:g} ms CPU per frame)",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
