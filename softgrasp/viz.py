"""Figures and coloured meshes of decompositions (the paper's Fig. 2 and 9).

matplotlib runs headless (Agg) here: figures are files, never windows.
"""

from __future__ import annotations

import numpy as np
import trimesh

from .segmentation import Segmentation


def segment_colors(result: Segmentation, seed: int = 0) -> np.ndarray:
    """An RGBA colour (0..1) per segment: distinct hues, fixed for a given seed.

    The largest segments take the ten strongly different ``tab10`` hues; the rest take
    ``tab20``'s, shuffled so that neighbouring small segments rarely share a colour.
    """
    import matplotlib

    strong = matplotlib.colormaps["tab10"]
    soft = matplotlib.colormaps["tab20"]
    n = len(result.segments)
    colors = [strong(i) for i in range(min(n, 10))]
    tail = np.arange(max(n - 10, 0))
    np.random.default_rng(seed).shuffle(tail)
    colors += [soft(i % 20) for i in tail]
    return np.array(colors).reshape(n, 4)


def colored_mesh(result: Segmentation, units_scale: float | None = None) -> trimesh.Trimesh:
    """A copy of the mesh with each face coloured by its segment, in the input's units."""
    mesh = result.mesh
    scale = units_scale if units_scale is not None else 1.0 / result.loaded.scale
    colors = (segment_colors(result)[result.face_labels] * 255).astype(np.uint8)
    out = trimesh.Trimesh(mesh.vertices * scale, mesh.faces, face_colors=colors, process=False)
    return out


def export_colored_mesh(result: Segmentation, path: str) -> None:
    """Write the coloured mesh (PLY, OBJ, GLB ... by suffix), lengths in the input's units."""
    colored_mesh(result).export(path)


def plot_segmentation(result: Segmentation, path: str, title: str | None = None,
                      max_legend: int = 8) -> None:
    """Render the mesh with one colour per segment and a legend of the largest ones."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    k = 1.0 / result.loaded.scale
    units = result.loaded.units
    mesh = result.mesh
    tri = mesh.vertices[mesh.faces] * k
    colors = segment_colors(result)[result.face_labels]
    # Simple Lambert shading from a fixed light so the shape reads in a still image.
    light = np.array([0.4, -0.5, 0.75])
    light /= np.linalg.norm(light)
    shade = 0.55 + 0.45 * np.clip(mesh.face_normals @ light, 0, 1)
    colors = colors.copy()
    colors[:, :3] *= shade[:, None]

    fig = plt.figure(figsize=(9, 6.5))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    ax.add_collection3d(Poly3DCollection(tri, facecolors=colors, edgecolors="none"))
    lo, hi = tri.reshape(-1, 3).min(axis=0), tri.reshape(-1, 3).max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=20, azim=-60)
    ax.set_xlabel(f"x [{units}]")
    ax.set_ylabel(f"y [{units}]")
    ax.set_zlabel(f"z [{units}]")
    seg_colors = segment_colors(result)
    handles = []
    for seg in result.segments[:max_legend]:
        semi = ", ".join("∞" if not np.isfinite(v) else f"{v * k:.1f}" for v in seg.semi_axes)
        label = f"#{seg.id} {seg.type.replace('_', ' ')}"
        if seg.type in ("ellipsoid", "elliptic_cylinder"):
            label += f" ({semi}) {units}"
        handles.append(Patch(color=seg_colors[seg.id], label=label))
    rest = len(result.segments) - max_legend
    if rest > 0:
        handles.append(Patch(color="white", label=f"... and {rest} smaller regions"))
    ax.legend(handles=handles, loc="upper left", fontsize=8, frameon=False)
    ax.set_title(title or f"{result.loaded.source}: {len(result.segments)} quadric regions")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)
