"""Pictures of a run: the draw-down like the seed's Figure 9 (a side view of both boxes with the
fitted flank lines and their angles, and the discharged-mass curve with the fitted flow rate),
and the lifting cylinder's heap (a section through its axis with the mean angle, and the angle
of each sector with its fit's R²)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["drawdown_pictures", "lifting_cylinder_picture"]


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


def lifting_cylinder_picture(scene: Any, result: Any, out: Path) -> Path:
    """``lifting-cylinder.png``: the heap cut through its axis (particles within two diameters
    of the plane y = 0) with lines at the mean angle over the fitted band, and each sector's angle
    with its R² (sectors under R² = 0.8 hatched). Returns the file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    sim = scene.sim
    pos, rad = sim.positions, sim.radii
    slab = np.abs(pos[:, 1]) < 4 * float(rad.max())
    reach = float(np.abs(pos[:, 0]).max() + rad.max())
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 4.5), gridspec_kw={"width_ratios": [2.2, 1]})
    order = np.argsort(pos[slab, 1])
    xs, zs, rs = pos[slab, 0][order], pos[slab, 2][order], rad[slab][order]
    pc = PatchCollection([Circle((x, z), r) for x, z, r in zip(xs, zs, rs)], cmap="copper", alpha=0.9, linewidths=0)
    pc.set_array(np.abs(pos[slab, 1][order]))
    ax.add_collection(pc)
    top, slope = result.height_m, np.tan(np.radians(result.angle_deg))
    if np.isfinite(slope) and slope > 0:
        # The mean angle drawn over the band the sectors are fitted in (15-85 % of the height),
        # through the heap's edge at half height in this section.
        half = (zs + rs) >= 0.5 * top
        if half.any():
            r50 = float(np.percentile(np.abs(xs[half]) + rs[half], 98))
            z = np.array([0.15, 0.85]) * top
            r = r50 + (0.5 * top - z) / slope
            for side in (-1, 1):
                ax.plot(side * r, z, "c-", lw=2.5)
    ax.axhline(0, color="k", lw=2)
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-0.01, max(top * 1.4, 0.02))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"lifting cylinder: heap angle {result.angle_deg:.1f} ± {result.angle_spread_deg:.1f}° ({result.n_particles} particles)")
    angles, r2 = np.array(result.sector_angles_deg, float), np.array(result.sector_r2, float)
    good = r2 >= 0.8
    k = np.arange(len(angles))
    bx.bar(k[good], angles[good], color="tab:brown")
    bx.bar(k[~good], angles[~good], color="white", edgecolor="tab:brown", hatch="//")
    for i, (a, q) in enumerate(zip(angles, r2)):
        if np.isfinite(a):
            bx.annotate(f"{q:.2f}", (i, a), ha="center", va="bottom", fontsize=8)
    bx.axhline(result.angle_deg, color="c", lw=1.5)
    bx.set_xticks(k)
    bx.set_xlabel("sector (R² of its fit above each bar; hatched: R² < 0.8)")
    bx.set_ylabel("angle (°)")
    fig.tight_layout()
    path = out / "lifting-cylinder.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
