"""track.png: the run from above (pool, path, targets with their acceptance circles, obstacles
and their paths) and the depth over time with the targets' depths; avoid.png (runs with
obstacles): the avoidance state the robot reported (SUR_AVOIDANCE), its timing (time to the
zone against k max(t_L, t_R)), the true surface clearance over time, and what the robot's
obstacle table held (SUR_TRACK): per obstacle the distance from its true centre to the nearest
entry, a gap where the robot did not know it was there (belief.py) (matplotlib, Agg, no global
pyplot state)."""

from __future__ import annotations

import io

import numpy as np

__all__ = ["track_png", "avoid_png"]

AVOID_STATES = ["clear", "watch", "avoid", "emergency", "depth", "give way"]


def track_png(scn, rec, world) -> bytes:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Rectangle

    tr = np.asarray(rec.truth, dtype=float) if rec.truth else np.zeros((0, 10))
    fig = Figure(figsize=(11, 4.6))
    ax, az = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    (x0, x1), (y0, y1), (_, zf) = scn.pool_bounds_m()
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, lw=1.5, color="0.3", label="pool walls"))
    if len(tr):
        ax.plot(tr[:, 1], tr[:, 2], "-", lw=1.2, color="tab:blue", label="robot (truth)")
        ax.plot(tr[0, 1], tr[0, 2], "^", ms=9, color="tab:green", label="start")
        ax.plot(tr[-1, 1], tr[-1, 2], "s", ms=7, color="tab:blue", label="end")
    for k, tg in enumerate(rec.targets):
        x, y, _ = tg["p"]
        ax.plot(x, y, "*", ms=11, color="tab:red" if tg["t"] is None else "tab:orange",
                label="target (reached: orange)" if k == 0 else None)
        ax.add_patch(Circle((x, y), tg["radius"], fill=False, ls="--", lw=0.8, color="tab:red"))
        ax.annotate(str(tg["seq"]), (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
    for i, o in enumerate(world.env.obstacles):
        ts = [0.0, world.t] if o.path is None else list(o.path[:, 0]) + [world.t]
        pts = np.array([o.position(t) for t in ts])
        ax.plot(pts[:, 0], pts[:, 1], ":", lw=0.8, color="0.4")
        c = o.position(0.0)
        ax.add_patch(Circle((c[0], c[1]), o.radius_m, color="tab:purple", alpha=0.35,
                            label="obstacle at t=0" if i == 0 else None))
        ax.annotate(f"O{i}", (c[0], c[1]), fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlim(x0 - 0.1, x1 + 0.1)
    ax.set_ylim(y1 + 0.1, y0 - 0.1)          # y across, drawn downwards: W seen from above, z down
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scn.path.name}: top view", fontsize=9)
    ax.legend(loc="lower right", fontsize=7)
    if len(tr):
        az.plot(tr[:, 0], tr[:, 3], lw=1.2, color="tab:blue", label="depth (truth)")
    for tg in rec.targets:
        if tg["t"] is not None:
            az.plot(tg["t"], tg["p"][2], "*", ms=9, color="tab:orange")
        az.axhline(tg["p"][2], lw=0.5, ls="--", color="tab:red")
    az.axhline(scn.robot.float_depth_m, lw=0.8, ls=":", color="tab:green", label="float depth")
    az.set_ylim(zf + 0.05, -0.2)
    az.set_xlabel("t (s)")
    az.set_ylabel("depth z (m)")
    az.set_title("depth over time (targets dashed, reached *)", fontsize=9)
    az.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def avoid_png(scn, rec, tele, start_t) -> bytes:
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from .belief import MATCH_M, errors

    fig = Figure(figsize=(11, 8.4))
    a1, a2, a3, a4 = (fig.add_subplot(4, 1, k) for k in (1, 2, 3, 4))
    av = np.asarray(tele.avoid, dtype=float) if tele.avoid else np.zeros((0, 6))
    if len(av):
        a1.step(av[:, 0], av[:, 1], where="post", color="tab:purple")
        fin = lambda v: np.where(np.isfinite(v), v, np.nan)  # noqa: E731
        a2.plot(av[:, 0], fin(av[:, 2]), ".", ms=3, color="tab:red", label="time to the zone t_zone")
        a2.plot(av[:, 0], fin(np.maximum(av[:, 3], av[:, 4])), ".", ms=3, color="tab:blue",
                label="max(t_L, t_R)")
    a1.set_yticks(range(len(AVOID_STATES)))
    a1.set_yticklabels(AVOID_STATES, fontsize=7)
    a1.set_ylim(-0.5, len(AVOID_STATES) - 0.5)
    a1.set_title(f"{scn.path.name}: avoidance ({scn.sim.avoid}) as the robot reported it", fontsize=9)
    a2.set_ylim(0, 15)
    a2.set_ylabel("s")
    a2.legend(loc="upper right", fontsize=7)
    cl = np.asarray(rec.clearance, dtype=float) if rec.clearance else np.zeros((0, 2))
    if len(cl):
        a3.plot(cl[:, 0], cl[:, 1], lw=1.0, color="tab:green", label="true surface clearance (nearest obstacle)")
        a3.axhline(0.0, color="tab:red", lw=0.8, label="contact")
        a3.set_ylim(min(-0.05, float(cl[:, 1].min()) - 0.05), min(2.0, float(cl[:, 1].max()) + 0.1))
    a3.set_ylabel("m")
    a3.legend(loc="upper right", fontsize=7)
    for oid, e in sorted(errors(tele.track, rec.obstacles).items()):
        a4.plot(e[:, 0], e[:, 1], lw=1.0, label=f"O{oid}")
    a4.set_ylim(0.0, MATCH_M)
    a4.set_xlabel("t (s)")
    a4.set_ylabel("m")
    a4.set_title("the robot's obstacle table (SUR_TRACK): distance from each obstacle's true centre to the "
                 f"nearest entry (none within {MATCH_M:g} m: a gap)", fontsize=9)
    if tele.track:
        a4.legend(loc="upper right", fontsize=7, ncol=5)
    for ax in (a1, a2, a3, a4):
        if start_t is not None:
            ax.axvline(start_t, color="0.6", lw=0.6, ls=":")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()
