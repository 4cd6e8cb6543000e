"""Render modes of the environments: ``ansi`` (a text table) and ``rgb_array`` (side and top
view of the vehicle from its geometry with the placed sensors, and the last MAC matrix).

``rgb_array`` draws on a matplotlib ``Figure`` with the Agg canvas (no pyplot state, no window).
matplotlib is not a base dependency of railenv: it is imported only here, when that mode is
used, and a missing one raises Gymnasium's ``DependencyNotInstalled`` naming the extra
(``pip install 'railenv[render]'``).
"""

from __future__ import annotations

import numpy as np

from railenv.sensors import candidate_sites

#: Drawing heights [m] of the body levels in the side view (schematic, not to scale).
_LEVEL_Z = {"body": 2.4, "bogie": 1.0, "wheel": 0.45, "rail": 0.0}
_CLASS_COLOURS = {"axle_box": "tab:red", "bogie": "tab:orange", "body": "tab:blue"}


def ansi(vehicle, site_names, placed, evaluation) -> str:
    """A text table: every candidate site, whether a sensor is on it, and the last score."""
    catalogue = candidate_sites(vehicle)
    lines = [f"{vehicle.name}: {len(placed)} sensor(s) placed",
             f"{'site':<24}{'class':<10}{'x [m]':>8}{'y [m]':>8}  sensor"]
    for name in site_names:
        s = catalogue[name]
        lines.append(f"{name:<24}{s.cost_class:<10}{s.x_m:>8.2f}{s.y_m:>8.2f}  "
                     f"{'#' if name in placed else '.'}")
    if evaluation is not None:
        lines.append("score terms:")
        lines.extend(f"  {k:<32}{v:>10.4f}" for k, v in evaluation.score_terms.items())
        lines.extend(f"  note ({k}): {v}" for k, v in evaluation.messages.items())
    return "\n".join(lines) + "\n"


def _level(site) -> str:
    if site.body == "body":
        return "body"
    if site.cost_class == "bogie":
        return "bogie"
    return "rail" if site.body == "rail" else "wheel"


def rgb_array(vehicle, site_names, placed, evaluation) -> np.ndarray:
    """An (H, W, 3) uint8 image of the vehicle, its sensors and the last MAC matrix."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as error:  # pragma: no cover - matplotlib is a declared extra
        from gymnasium.error import DependencyNotInstalled

        raise DependencyNotInstalled(
            "render_mode='rgb_array' needs matplotlib: pip install 'railenv[render]'"
        ) from error
    catalogue = candidate_sites(vehicle)
    fig = Figure(figsize=(9.6, 4.8), dpi=80)
    canvas = FigureCanvasAgg(fig)
    side = fig.add_subplot(2, 2, 1)
    top = fig.add_subplot(2, 2, 3)
    mac_ax = fig.add_subplot(1, 2, 2)
    xs = [b.x_m for b in vehicle.bodies] + [c.x_m for c in vehicle.contacts]
    x_lo, x_hi = min(xs) - 3.0, max(xs) + 3.0
    side.plot([x_lo, x_hi], [0, 0], color="0.3", lw=2)
    body_sites = [s for s in catalogue if s.body == "body"]
    if body_sites:
        b_lo = min(s.x_m for s in body_sites)
        b_hi = max(s.x_m for s in body_sites)
        side.add_patch(_rect(b_lo, _LEVEL_Z["body"] - 0.35, b_hi - b_lo, 0.7, "0.85"))
    for body in vehicle.bodies:
        if body.name.startswith("bogie"):
            side.add_patch(_rect(body.x_m - 1.6, _LEVEL_Z["bogie"] - 0.2, 3.2, 0.4, "0.7"))
    for c in vehicle.contacts:
        side.add_patch(_circle(c.x_m, _LEVEL_Z["wheel"], 0.45))
    for name in site_names:
        s = catalogue[name]
        on = name in placed
        kwargs = {"color": _CLASS_COLOURS[s.cost_class], "s": 60 if on else 12,
                  "marker": "v" if on else ".", "zorder": 3, "alpha": 1.0 if on else 0.4}
        side.scatter([s.x_m], [_LEVEL_Z[_level(s)] + (0.45 if on else 0.0)], **kwargs)
        top.scatter([s.x_m], [s.y_m], **kwargs)
    side.set(xlim=(x_hi, x_lo), ylim=(-0.3, 3.3), yticks=[], title="side view (axle 1 left)",
             xlabel="x [m]")
    top.set(xlim=(x_hi, x_lo), ylim=(-1.6, 1.6), xlabel="x [m]", ylabel="y [m]",
            title="top view")
    if evaluation is not None and evaluation.mac_matrix.size:
        image = mac_ax.imshow(evaluation.mac_matrix, vmin=0, vmax=1, cmap="viridis")
        fig.colorbar(image, ax=mac_ax, fraction=0.046)
        mac_ax.set(xlabel="estimated mode", ylabel="target mode",
                   title=f"MAC, score {evaluation.score:.3f}")
    else:
        mac_ax.text(0.5, 0.5, "no evaluation yet" if evaluation is None else "no mode found",
                    ha="center", va="center")
        mac_ax.set_axis_off()
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _rect(x, y, w, h, colour):
    from matplotlib.patches import Rectangle

    return Rectangle((x, y), w, h, facecolor=colour, edgecolor="0.3")


def _circle(x, y, r):
    from matplotlib.patches import Circle

    return Circle((x, y), r, facecolor="white", edgecolor="0.3")
