"""Closed loop over real HTTP (issue 17): `controller` (none | cffca | pi) and `sensors` in a simulation request,
`series.sensors` and `events.phases` in its result, 422s past the caps (document 004's pencil on dhmn5)."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from tests.api.conftest import API
from tests.api.test_simulations import http, preset_body, url, wait  # noqa: F401  (module fixtures)

PHASES = ("approach", "contact", "loading", "holding", "release")


@pytest.fixture(scope="module")
def pencil(http):  # noqa: F811
    return {**preset_body(http, "dhmn5", "pencil"), "duration": 1.5, "dt": 0.001, "lift_at": 1.3}


def test_cffca_pencil_over_rest_returns_sensors_and_phases(http, pencil):  # noqa: F811
    body = {**pencil, "controller": {"kind": "cffca"}}
    state = wait(http, http.post(f"{API}/simulations", json=body).json()["id"])
    assert state["status"] == "done", state["error"]
    r = state["result"]
    # F_q = G / f from the request's own object (004: m g / f), independently of the server's code
    mass, mu = body["object"]["mass"], body["friction"]["mu"] or body["object"]["mu"]
    assert r["target_force"] == pytest.approx(mass * float(np.linalg.norm(body["gravity"])) / mu, rel=1e-12)
    assert "CFFCA" in r["controller"] and not any("chattered" in w for w in r["warnings"])  # dt = 1 ms
    phases = r["events"]["phases"]
    names = [p["phase"] for p in phases]
    assert names == list(PHASES[: len(names)]) and "holding" in names  # in 004's order, none skipped
    times = [p["t"] for p in phases]
    assert times == sorted(times)
    s = r["series"]
    readings = np.array(s["sensors"])
    assert len(s["sensor_sites"]) == 20 and readings.shape == (len(s["t"]), 20)
    t = np.array(s["t"])
    window = (t > 0.9) & (t < 1.3)
    total = np.where(readings > 0.02, readings, 0.0)[window].sum(axis=1)  # ΣF as the controller sums it
    assert np.abs(total - r["target_force"]).max() <= 0.03  # 004's pencil band (±0.03 N); measured 0.022 N
    csv_text = http.get(f"{API}/simulations/{state['id']}/series.csv").text
    header = next(csv.reader(io.StringIO(csv_text)))
    assert [h for h in header if h.startswith("pad:")] == [f"pad:{n}" for n in s["sensor_sites"]]


def test_open_loop_still_reports_sensors_without_phases(http, pencil):  # noqa: F811
    body = {**pencil, "duration": 0.2, "lift_at": None}
    r = wait(http, http.post(f"{API}/simulations", json=body).json()["id"])["result"]
    assert r["controller"] == "" and r["target_force"] is None and r["events"]["phases"] == []
    assert np.array(r["series"]["sensors"]).shape == (len(r["series"]["t"]), 20)


def test_closed_loop_errors_are_422_naming_the_field(http, pencil):  # noqa: F811
    cases = [
        ({**pencil, "controller": {"kind": "warp"}}, "controller"),
        ({**pencil, "controller": {"kind": "cffca", "speed": 50}}, "controller"),
        ({**pencil, "controller": {"kind": "pi", "ki": -1}}, "controller"),
        ({**pencil, "controller": {"kind": "cffca", "rate": 5000}}, "controller"),
        ({**pencil, "controller": {"kind": "cffca", "fingers": ["nope"]}}, "controller"),
        ({**pencil, "sensors": {"noise": -0.1}}, "sensors"),
        ({**pencil, "sensors": {"sample_rate": 1e6}}, "sensors"),
        ({**pencil, "sensors": {"pad_half_size": [0.01, 0.01]}}, "sensors"),
        ({**pencil, "lift_at": 2.0}, "lift_at"),
        ({**pencil, "gravity": [0, 0, 0], "controller": {"kind": "cffca"}}, "controller.target"),
    ]
    for body, field in cases:
        r = http.post(f"{API}/simulations", json=body)
        assert r.status_code == 422, (body, r.text)
        error = r.json()["error"]
        assert error["code"] and error["message"] and field in (error["field"] or ""), error
    quad4 = {**preset_body(http, "quad4", "cylinder3kg"), "duration": 0.5, "controller": {"kind": "pi"}}
    r = http.post(f"{API}/simulations", json=quad4)
    assert r.status_code == 422 and "sensor sites" in r.json()["error"]["message"]
    assert r.json()["error"]["field"] == "controller.kind"
    assert http.get(f"{API}/health").status_code == 200


def test_an_uploaded_hand_toml_declares_sensor_sites_and_pad_sizes(http, pencil):  # noqa: F811
    """dhmn5's files uploaded as a zip, its index fingertip pad shrunk to 1 mm in hand.toml: the uploaded hand has
    the 20 sites, and in the same pinch its shrunk pad reads nothing where dhmn5's reads the index's force."""
    from pathlib import Path

    from tests.api.conftest import zip_bytes

    folder = Path(__file__).resolve().parents[2] / "hands" / "dhmn5"
    toml = (folder / "hand.toml").read_text(encoding="utf-8")
    block = 'name = "index_distal_sensor"\n'
    assert block in toml
    toml = toml.replace(block, block + "size = [0.001, 0.001, 0.001]\n")
    data = zip_bytes({"pads/dhmn5.urdf": (folder / "dhmn5.urdf").read_text(encoding="utf-8"), "pads/hand.toml": toml})
    r = http.post(f"{API}/hands", files={"file": ("pads.zip", data)}, data={"id": "pads"})
    assert r.status_code == 201, r.text
    sensors = {x["name"]: x for x in http.get(f"{API}/hands/pads").json()["sensors"]}
    assert len(sensors) == 20 and sensors["index_distal_sensor"]["pad_half_size"] == [0.001, 0.001, 0.001]
    assert sensors["thumb_distal_sensor"]["pad_half_size"] == [0.024, 0.009, 0.005]  # the default
    readings = {}
    for hand_id in ("dhmn5", "pads"):
        body = {**pencil, "hand_id": hand_id, "controller": {"kind": "cffca"}}
        s = wait(http, http.post(f"{API}/simulations", json=body).json()["id"])["result"]["series"]
        k = s["sensor_sites"].index("index_distal_sensor")
        readings[hand_id] = max(row[k] for row in s["sensor_force"])
    assert readings["dhmn5"] > 0.05 and readings["pads"] == 0.0
