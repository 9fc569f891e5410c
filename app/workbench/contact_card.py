"""What a clicked contact carries, in words for the View tab: link, finger, normal and tangential
force, the share of the friction it uses, its cone margin and its position."""

from __future__ import annotations

import math

import numpy as np

from app.core.analyses import friction_use
from app.core.grasp import Contact


def contact_card(index: int, contact: Contact, f_contact: np.ndarray, cone_margin: np.ndarray, mu: float) -> str:
    """Markdown for contact `index` of a plan: `f_contact` (m, 3+) every contact's (f_x, f_y, f_n[, m_n])
    in N in its frame, `cone_margin` (m,) N ((mu/lambda) f_n - |f_t|), `mu` the friction coefficient."""
    every = np.asarray(f_contact, dtype=float).reshape(len(f_contact), -1)
    f, margin = every[index], float(np.asarray(cone_margin, dtype=float)[index])
    where = ", ".join(f"{v * 1e3:.1f}" for v in np.asarray(contact.p_world, dtype=float))
    head = f"**Contact {index + 1}** · link `{contact.link or '?'}` · finger {contact.finger or '–'}"
    if not np.all(np.isfinite(f[:3])):
        return f"{head}  \nno forces computed for this plan  \nat ({where}) mm"
    fn, ft = float(f[2]), float(np.hypot(f[0], f[1]))
    used = float(friction_use(every, mu)[index])
    used_text = f"{used * 100:.0f} %" if math.isfinite(used) else "–"
    margin_text = f"{margin:.3g} N" + (" (slipping)" if margin < 0 else "")
    return (
        f"{head}  \n"
        f"Fn = {fn:.3g} N · |Ft| = {ft:.3g} N  \n"
        f"friction used {used_text} of μ = {mu:.3g} · cone margin {margin_text}  \n"
        f"at ({where}) mm"
    )
