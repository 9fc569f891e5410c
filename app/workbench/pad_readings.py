"""A run's pad readings as the Simulate tab shows them during playback: the pads coloured on one scale, a bar per
pad, the phase at a sample (issue 17).

- `PadScale`: one colour scale for the whole run, from 0 N to the run's largest reading (the sensor range when
  nothing was read), on plotly's YlOrRd colours (pale yellow: nothing, dark red: the largest), linearly interpolated
  between its stops; its legend line says so. The colours of every sample are computed once per run (T × sites),
  so a frame only indexes them.
- `pad_bars_html`: one row per pad — its name (and the document's F_ij where the hand names it), a bar of the
  reading on the scale in the pad's colour, the reading in N (the exact value in `data-hb-value`) — and a head line
  with ΣF (pads above the noise floor, as the controller sums them) against F_q.
- `phase_at`: the grasp phase a sample's time lies in (`Events.phases`).
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from plotly.colors import hex_to_rgb, sequential, unlabel_rgb

from app.core.hand import HandModel
from app.sim.phases import CONTACT_FORCE, PhaseEvent
from app.sim.result import SimSeries

COLORSCALE = "YlOrRd"  # plotly's name: the scale's stops
_STOPS = np.array(  # (S, 3) 0–255, evenly spaced on [0, 1] (plotly writes some scales in hex, some as rgb())
    [hex_to_rgb(c) if c.startswith("#") else unlabel_rgb(c) for c in getattr(sequential, COLORSCALE)], dtype=float
)
IDLE_COLOR = (0, 190, 230)  # the sites' colour outside playback (app.workbench.sites.SITE_COLOR)


def scale_colors(values: np.ndarray, vmax: float) -> np.ndarray:
    """(..., 3) uint8: `values` (N) on the scale from 0 to `vmax` N (clipped)."""
    x = np.clip(np.asarray(values, dtype=float) / vmax, 0.0, 1.0)
    grid = np.linspace(0.0, 1.0, len(_STOPS))
    rgb = np.stack([np.interp(x, grid, _STOPS[:, c]) for c in range(3)], axis=-1)
    return np.rint(rgb).astype(np.uint8)


@dataclass(frozen=True, eq=False)
class PadScale:
    """A run's pad colours: every sample's, on one scale."""

    vmax: float  # N, the top of the scale
    of_range: bool  # True: the scale is the sensor range (the run read nothing)
    colors: np.ndarray  # (T, n_sites, 3) uint8

    @classmethod
    def of(cls, series: SimSeries, sensor_range: float) -> PadScale:
        peak = float(series.sensors.max(initial=0.0))
        vmax, of_range = (peak, False) if peak > 0 else (sensor_range, True)
        return cls(vmax, of_range, scale_colors(series.sensors, vmax))

    def legend(self) -> str:
        """The legend line (Markdown)."""
        top = "the sensor range (nothing was read)" if self.of_range else "the run's largest reading"
        return f"pads coloured by their reading: 0 N pale yellow → {self.vmax:.3f} N dark red ({top}; {COLORSCALE})"


def site_labels(hand: HandModel, sites: tuple[str, ...]) -> tuple[str, ...]:
    """Short pad names: the site without "_sensor", with the document's F_ij when hand.toml `[extra.sensor_index]`
    names it (dhmn5: "F11 thumb_distal")."""
    index = {v: k for k, v in hand.metadata.get("extra", {}).get("sensor_index", {}).items()}
    return tuple(f"{index[s]} {s.removesuffix('_sensor')}" if s in index else s.removesuffix("_sensor") for s in sites)


def phase_at(phases: tuple[PhaseEvent, ...], t: float) -> PhaseEvent | None:
    """The last phase entered at or before `t` s (None: no phases logged)."""
    current = None
    for p in phases:
        if p.t <= t + 1e-9:
            current = p
    return current


def pad_bars_html(
    labels: tuple[str, ...],
    readings: np.ndarray,
    colors: np.ndarray,
    vmax: float,
    t: float,
    target: float | None,
) -> str:
    """The bar panel at one sample: `readings` (n_sites,) N, their `colors` (n_sites, 3), the scale top `vmax` N,
    the sample's time `t` s, F_q `target` N (None: open loop)."""
    r = np.asarray(readings, dtype=float)
    total = float(r[r > CONTACT_FORCE].sum())
    head = f"pads at t = {t:.2f} s · ΣF {total:.3f} N"
    if target is not None:
        head += f" against F_q {target:.4g} N (ΔF {total - target:+.3f} N)"
    rows = [
        '<div class="hb-pads" style="font-size:0.78em;line-height:1.15">',
        f'<div class="hb-pads-head" data-hb-total="{total!r}" style="opacity:0.75;margin-bottom:2px">'
        f"{html.escape(head)}</div>",
    ]
    for label, value, rgb in zip(labels, r.tolist(), colors.tolist(), strict=True):
        rows.append(_row(label, value, vmax, tuple(rgb)))
    rows.append("</div>")
    return "".join(rows)


@lru_cache(maxsize=8192)
def _row(label: str, value: float, vmax: float, rgb: tuple[int, int, int]) -> str:
    width = 100.0 * min(max(value / vmax, 0.0), 1.0) if vmax > 0 else 0.0
    return (
        f'<div data-hb-site="{html.escape(label, quote=True)}" data-hb-value="{value!r}" '
        'style="display:flex;align-items:center;gap:4px;margin:0">'
        '<span style="width:46%;overflow:hidden;text-overflow:ellipsis;white-space:nowrap">'
        f"{html.escape(label)}</span>"
        '<span style="flex:1;height:8px;background:#e8eaed;position:relative;border-radius:2px">'
        f'<span style="position:absolute;left:0;top:0;bottom:0;width:{width:.1f}%;'
        f'background:rgb({rgb[0]},{rgb[1]},{rgb[2]});border-radius:2px"></span></span>'
        f'<span class="hb-pad-value" style="width:20%;text-align:right;font-variant-numeric:tabular-nums">'
        f"{value:.3f} N</span></div>"
    )
