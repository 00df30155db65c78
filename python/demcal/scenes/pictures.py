"""Pictures of a draw-down run, like the seed's Figure 9: a side view of both boxes with the
fitted flank lines and their angles, and the discharged-mass curve with the fitted flow rate."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["drawdown_pictures"]


def drawdown_pictures(scene: Any, result: Any, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    sim = scene.sim
    rig = scene.rig
    pos, rad = sim.positions, sim.radii
    wl, wu = rig.lower.width / 2, rig.upper.width / 2
    w = max(wl, wu)
    zb, zp, zt = rig.plate_bottom, rig.plate_top, rig.top
    fig, ax = plt.subplots(figsize=(10, 10 * (zt + 0.05) / (2 * w + 0.1)))
    order = np.argsort(pos[:, 1])  # far particles first
    colours = np.where(pos[order, 2] < zb, 0.3, 0.7)
    pc = PatchCollection([Circle((pos[i, 0], pos[i, 2]), rad[i]) for i in order], cmap="copper", alpha=0.9, linewidths=0)
    pc.set_array(colours)
    pc.set_clim(0, 1)
    ax.add_collection(pc)
    o = rig.outlet
    s0, s1 = o.offset - o.width / 2, o.offset + o.width / 2
    b0, b1 = o.offset - o.bottom_width / 2, o.offset + o.bottom_width / 2
    ax.plot([-wl, -wl, wl, wl], [rig.lower.height, 0, 0, rig.lower.height], "k-", lw=2)
    ax.plot([-wu, -wu], [zp, zt], "k-", lw=2)
    ax.plot([wu, wu], [zp, zt], "k-", lw=2)
    # The plates, in section (bevelled slot edges), drawn at least 3 mm thick to be seen.
    lift = max(zp - zb, 0.003)
    ax.fill([-w, s0, b0, -w], [zb + lift, zb + lift, zb, zb], color="k")
    ax.fill([s1, w, w, b1], [zb + lift, zb + lift, zb, zb], color="k")
    bound = " (geometry-bound)" if result.beta_geometry_bound else ""
    for name, f in result.flanks.items():
        if not np.isfinite(f.angle_deg):
            continue
        x = np.linspace(f.x_range[0], f.x_range[1], 2)
        ax.plot(x, f.slope * x + f.intercept, "c-", lw=2.5)
        label = ("β" if name.startswith("beta") else "φ") + f" = {f.angle_deg:.1f}°"
        ax.annotate(label, (x.mean(), f.slope * x.mean() + f.intercept + 0.02), color="c", fontsize=12, ha="center",
                    bbox=dict(facecolor="black", alpha=0.5, pad=2))
    ax.set_xlim(-w - 0.05, w + 0.05)
    ax.set_ylim(-0.02, zt + 0.03)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"draw-down ({rig.name}): β_DD = {result.beta_dd_deg:.1f}°{bound}, φ_DD = {result.phi_dd_deg:.1f}°, "
                 f"m_DD = {result.m_dd_kg:.2f} kg, ṁ_DD = {result.mdot_dd_kg_s:.2f} kg/s")
    fig.tight_layout()
    fig.savefig(out / "drawdown.png", dpi=110)
    plt.close(fig)

    t = np.array([s[0] for s in result.mass_flow])
    m = np.array([s[1] for s in result.mass_flow])
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, m, "b-", label="mass in the lower box")
    if np.isfinite(result.mdot_dd_kg_s) and len(t):
        from demcal.measure import flow_rate

        rate, c, _ = flow_rate(t, m)
        sel = (m >= 0.2 * m.max()) & (m <= 0.8 * m.max())
        ax.plot(t[sel], rate * t[sel] + c, "r--", lw=2, label=f"fit: {rate:.2f} kg/s")
    ax.set_xlabel("time after opening (s)")
    ax.set_ylabel("discharged mass (kg)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "mass_flow.png", dpi=110)
    plt.close(fig)
