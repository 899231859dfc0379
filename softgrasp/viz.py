"""Figures and coloured copies of decompositions (the paper's Fig. 2 and 9).

matplotlib runs headless (Agg) here: figures are files, never windows.
"""

from __future__ import annotations

import numpy as np

from .outputs import atomic_output
from .segmentation import Segmentation
from .shapes import GRASPABLE_TYPES

__all__ = ["export_colored", "plot_segmentation", "segment_colors"]


def segment_colors(result: Segmentation, seed: int = 0) -> np.ndarray:
    """An RGBA colour (0..1) per segment: distinct hues, fixed for a given seed.

    The largest segments take the ten strongly different ``tab10`` hues; the rest take
    ``tab20``'s, shuffled so that neighbouring small segments rarely share a colour.
    """
    import matplotlib

    strong = matplotlib.colormaps["tab10"]
    soft = matplotlib.colormaps["tab20"]
    n = len(result.segments)
    colors: list = [strong(i) for i in range(min(n, 10))]
    tail = np.arange(max(n - 10, 0))
    np.random.default_rng(seed).shuffle(tail)
    colors += [soft(i % 20) for i in tail]
    return np.array(colors).reshape(n, 4)


def export_colored(result: Segmentation, path: str) -> None:
    """Write the surface coloured by region (a mesh's faces, a cloud's points), lengths in
    the input's units; the format follows the suffix."""
    result.surface.write_colored(path, segment_colors(result)[result.labels])


def _legend_label(seg, k: float, units: str, element_name: str, count_elements: bool) -> str:
    semi = ", ".join("∞" if not np.isfinite(v) else f"{v * k:.1f}" for v in seg.semi_axes)
    label = f"#{seg.id} {seg.type.replace('_', ' ')}"
    if count_elements:
        label += f" ({seg.element_count} {element_name})"
    if seg.type in GRASPABLE_TYPES:
        label += f" ({semi}) {units}"
    return label


def plot_segmentation(result: Segmentation, path: str, title: str | None = None,
                      max_legend: int = 8, max_points: int = 20000) -> None:
    """Render the regions, one colour each, with the largest ones in a legend.

    A mesh is drawn as shaded faces; a point cloud as shaded points, at most
    ``max_points`` of them.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    surface = result.surface
    k = 1.0 / surface.scale
    colors = segment_colors(result)
    # Simple Lambert shading from a fixed light so the shape reads in a still image.
    light = np.array([0.4, -0.5, 0.75])
    light /= np.linalg.norm(light)
    fig = plt.figure(figsize=(9, 6.5))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    pts = surface.element_corners() * k
    shade = 0.55 + 0.45 * np.clip(surface.element_normals() @ light, 0, 1)
    points = pts.shape[1] == 1
    if points:
        step = max(1, len(pts) // max_points)
        c = colors[result.labels][:, :3] * shade[:, None]
        ax.scatter(*pts[::step, 0].T, c=c[::step], s=2, depthshade=False)
    else:
        c = colors[result.labels].copy()
        c[:, :3] *= shade[:, None]
        ax.add_collection3d(Poly3DCollection(pts, facecolors=c, edgecolors="none"),
                            autolim=False)
    flat = pts.reshape(-1, 3)
    lo, hi = flat.min(axis=0), flat.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    for setter, value in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(value - half, value + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=20, azim=-60)
    for axis, setter in zip("xyz", (ax.set_xlabel, ax.set_ylabel, ax.set_zlabel),
                            strict=True):
        setter(f"{axis} [{surface.units}]")
    handles = [Patch(color=colors[seg.id],
                     label=_legend_label(seg, k, surface.units, surface.element_name, points))
               for seg in result.segments[:max_legend]]
    rest = len(result.segments) - max_legend
    if rest > 0:
        handles.append(Patch(color="white", label=f"... and {rest} smaller regions"))
    ax.legend(handles=handles, loc="upper left", fontsize=8, frameon=False)
    ax.set_title(title or f"{surface.source}: {len(result.segments)} quadric regions "
                 f"from {surface.element_count} {surface.element_name}")
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=130)
    plt.close(fig)
