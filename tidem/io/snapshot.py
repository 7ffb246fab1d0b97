"""PNG snapshots of particle packings, drawn with Pillow only.

``snapshot_2d`` draws disks; ``snapshot_3d`` draws spheres either projected
onto a coordinate plane (far particles first, so near ones cover them) or
cut by a slice (only spheres crossing the slice, at their cut radius).
Particles are coloured by a value through a small built-in colormap and the
image carries a colour bar with the value range. The vertical axis points
up (image rows are flipped).

Image layout: the domain's longer side spans ``size`` pixels; a title strip
sits above it and the colour bar to its right (see ``snapshot_frame``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .atomic import atomic_open

__all__ = ["snapshot_2d", "snapshot_3d", "snapshot_frame", "SnapshotFrame",
           "apply_colormap", "COLORMAPS", "VIEWS"]

# Anchor colours sampled from the matplotlib maps of the same names;
# linear interpolation between them is visually indistinguishable at this size.
COLORMAPS = {
    "viridis": np.array([(68, 1, 84), (72, 40, 120), (62, 73, 137), (49, 104, 142), (38, 130, 142),
                         (31, 158, 137), (53, 183, 121), (110, 206, 88), (253, 231, 37)], float),
    "plasma": np.array([(13, 8, 135), (84, 2, 163), (139, 10, 165), (185, 50, 137), (219, 92, 104),
                        (244, 136, 73), (254, 188, 43), (240, 249, 33)], float),
    "coolwarm": np.array([(59, 76, 192), (124, 159, 249), (192, 212, 245), (221, 221, 221),
                          (242, 203, 183), (238, 132, 104), (180, 4, 38)], float),
    "gray": np.array([(0, 0, 0), (255, 255, 255)], float),
}

NAN_COLOR = (160, 160, 160)
BACKGROUND = (255, 255, 255)
TEXT_COLOR = (0, 0, 0)
WALL_COLOR = (40, 40, 40)
FRAME_COLOR = (190, 190, 190)

PAD = 12                # blank border around the plot area
HEADER = 28             # title strip above the plot area
LEGEND_WIDTH = 110      # colour bar, its tick labels and its rotated label
BAR_WIDTH = 18
MIN_BAR_HEIGHT = 120
OUTLINE_MIN_RADIUS = 3  # px; smaller disks would be all outline

# view -> (horizontal axis, vertical axis, depth axis, depth sign towards the viewer).
# Right-handed views: 'xz' is seen from -y, 'yz' from +x, 'xy' from +z.
VIEWS = {"xz": (0, 2, 1, -1.0), "yz": (1, 2, 0, 1.0), "xy": (0, 1, 2, 1.0)}


# --------------------------------------------------------------------------
# Colour
# --------------------------------------------------------------------------

def apply_colormap(fraction, cmap: str = "viridis") -> np.ndarray:
    """Map values in [0, 1] to RGB uint8 rows; NaN becomes grey."""
    if cmap not in COLORMAPS:
        raise ValueError(f"unknown colormap {cmap!r}; available: {', '.join(COLORMAPS)}")
    table = COLORMAPS[cmap]
    t = np.asarray(fraction, dtype=np.float64)
    nan = np.isnan(t)
    position = np.clip(np.where(nan, 0.0, t), 0.0, 1.0) * (len(table) - 1)
    below = np.minimum(position.astype(np.int64), len(table) - 2)
    weight = (position - below)[..., None]
    rgb = table[below] * (1.0 - weight) + table[below + 1] * weight
    rgb[nan] = NAN_COLOR
    return np.rint(rgb).astype(np.uint8)


def _value_range(values: np.ndarray, vmin, vmax) -> tuple[float, float]:
    finite = values[np.isfinite(values)]
    lo = float(finite.min()) if vmin is None and finite.size else (0.0 if vmin is None else float(vmin))
    hi = float(finite.max()) if vmax is None and finite.size else (1.0 if vmax is None else float(vmax))
    return lo, hi


def _colors_for(values, vmin, vmax, cmap: str) -> tuple[np.ndarray, tuple[float, float]]:
    values = np.asarray(values, dtype=np.float64)
    lo, hi = _value_range(values, vmin, vmax)
    span = hi - lo
    fraction = (values - lo) / span if span > 0 else np.full_like(values, 0.5)
    return apply_colormap(fraction, cmap), (lo, hi)


# --------------------------------------------------------------------------
# Layout
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class SnapshotFrame:
    """Mapping from world coordinates of the viewed plane to image pixels."""

    lo: tuple[float, float]
    hi: tuple[float, float]
    scale: float                   # pixels per metre
    left: int                      # plot area position and size in the image
    top: int
    width: int
    height: int
    image_size: tuple[int, int]

    def to_pixels(self, points) -> np.ndarray:
        """(N, 2) world points -> (N, 2) image pixel coordinates (y down)."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        x = self.left + (points[:, 0] - self.lo[0]) * self.scale
        y = self.top + (self.hi[1] - points[:, 1]) * self.scale
        return np.column_stack([x, y])


def snapshot_frame(lo, hi, size: int = 800) -> SnapshotFrame:
    """Layout for a view of the rectangle ``lo``..``hi`` (2 coordinates each)."""
    lo = np.asarray(lo, dtype=np.float64)[:2]
    hi = np.asarray(hi, dtype=np.float64)[:2]
    extent = hi - lo
    if np.any(extent <= 0):
        raise ValueError(f"snapshot region must have hi > lo, got lo={lo.tolist()} hi={hi.tolist()}")
    scale = size / extent.max()
    width, height = (max(1, int(round(e * scale))) for e in extent)
    image_size = (PAD + width + PAD + LEGEND_WIDTH, HEADER + max(height, MIN_BAR_HEIGHT) + PAD)
    return SnapshotFrame(tuple(lo), tuple(hi), scale, PAD, HEADER, width, height, image_size)


# --------------------------------------------------------------------------
# Drawing
# --------------------------------------------------------------------------

def _font():
    return ImageFont.load_default()


def _draw_disks(draw: ImageDraw.ImageDraw, centers: np.ndarray, radii: np.ndarray,
                colors: np.ndarray, width: int, height: int, bodies=None) -> None:
    """Disks in the given order (later ones cover earlier ones).  ``bodies``: a body
    index per disk (-1: a body of its own); the disks of one body (a clump's
    pebbles) are drawn as one silhouette, their outlines first and the fills over
    them, so only the outline of their union shows."""
    r = np.maximum(radii, 0.5)
    x, y = centers[:, 0], centers[:, 1]
    visible = (x + r >= 0) & (x - r <= width) & (y + r >= 0) & (y - r <= height)
    x, y, r, colors = x[visible], y[visible], r[visible], colors[visible]
    boxes = np.column_stack([x - r, y - r, x + r, y + r])
    fills = list(map(tuple, colors.tolist()))
    edges = list(map(tuple, (colors * 0.6).astype(np.uint8).tolist()))
    small = (r < OUTLINE_MIN_RADIUS).tolist()
    ellipse = draw.ellipse
    if bodies is None:
        for box, fill, edge, no_outline in zip(boxes.tolist(), fills, edges, small):
            ellipse(box, fill=fill, outline=None if no_outline else edge)
        return
    b = np.asarray(bodies)[visible]
    b = np.where(b < 0, -1 - np.arange(len(b)), b)      # a free disk is a body of its own
    _, first, group_of = np.unique(b, return_index=True, return_inverse=True)
    order = np.argsort(first[group_of], kind="stable")  # bodies in the order they first appear
    key = first[group_of][order]
    starts = np.flatnonzero(np.diff(key, prepend=-1) != 0).tolist() + [len(b)]
    inner = (boxes + np.array([1.0, 1.0, -1.0, -1.0])).tolist()
    for a, e in zip(starts[:-1], starts[1:]):
        group = order[a:e].tolist()
        for k in group:
            if not small[k]:
                ellipse(boxes[k].tolist(), fill=edges[k])
        for k in group:
            ellipse(boxes[k].tolist() if small[k] else inner[k], fill=fills[k])


def _draw_polylines(draw: ImageDraw.ImageDraw, lines: Sequence[np.ndarray]) -> None:
    for line in lines:
        draw.line([tuple(p) for p in line.tolist()], fill=WALL_COLOR, width=2)


def _text_size(font, text: str) -> tuple[int, int]:
    left, top, right, bottom = font.getbbox(text)
    return right - left, bottom - top


def _draw_rotated_label(image: Image.Image, text: str, right: int, center_y: int, font) -> None:
    w, h = _text_size(font, text)
    label = Image.new("RGBA", (w + 2, h + 4), (0, 0, 0, 0))
    ImageDraw.Draw(label).text((1, 0), text, fill=TEXT_COLOR + (255,), font=font)
    label = label.rotate(90, expand=True)
    image.paste(label, (right - label.width, center_y - label.height // 2), label)


def _draw_colorbar(image: Image.Image, frame: SnapshotFrame, cmap: str,
                   value_range: tuple[float, float], label: str) -> None:
    draw, font = ImageDraw.Draw(image), _font()
    x0, top = frame.left + frame.width + PAD, frame.top
    bar_height = frame.image_size[1] - PAD - top
    gradient = apply_colormap(np.linspace(1.0, 0.0, bar_height), cmap)
    image.paste(Image.fromarray(np.repeat(gradient[:, None, :], BAR_WIDTH, axis=1), "RGB"), (x0, top))
    draw.rectangle([x0, top, x0 + BAR_WIDTH - 1, top + bar_height - 1], outline=TEXT_COLOR)
    vmin, vmax = value_range
    text_x = x0 + BAR_WIDTH + 4
    _, text_h = _text_size(font, "0")
    draw.text((text_x, top), f"{vmax:.3g}", fill=TEXT_COLOR, font=font)
    draw.text((text_x, top + bar_height - text_h - 4), f"{vmin:.3g}", fill=TEXT_COLOR, font=font)
    if label:
        _draw_rotated_label(image, label, frame.image_size[0] - 2, top + bar_height // 2, font)


def _render(path, frame: SnapshotFrame, centers_world: np.ndarray, radii_world: np.ndarray,
            colors: np.ndarray, value_range, cmap: str, label: str, title: str,
            walls_world: Sequence[np.ndarray], bodies=None) -> Image.Image:
    image = Image.new("RGB", frame.image_size, BACKGROUND)
    # A separate layer (plot area plus margin) keeps particles that stick out
    # of the domain, and walls far outside it, off the title and colour bar.
    layer_origin = np.array([frame.left - PAD, frame.top - PAD], dtype=np.float64)
    layer = Image.new("RGB", (frame.width + 2 * PAD, frame.height + 2 * PAD), BACKGROUND)
    draw = ImageDraw.Draw(layer)
    draw.rectangle([PAD - 1, PAD - 1, PAD + frame.width, PAD + frame.height], outline=FRAME_COLOR)
    centers = frame.to_pixels(centers_world) - layer_origin
    _draw_disks(draw, centers, np.asarray(radii_world, float) * frame.scale, colors, layer.width,
                layer.height, bodies)
    _draw_polylines(draw, [frame.to_pixels(w) - layer_origin for w in walls_world])
    image.paste(layer, tuple(int(c) for c in layer_origin))
    _draw_colorbar(image, frame, cmap, value_range, label)
    if title:
        ImageDraw.Draw(image).text((PAD, 3), title, fill=TEXT_COLOR, font=_font())
    with atomic_open(path, "wb") as handle:
        image.save(handle, format="PNG")
    return image


def _check_particles(positions, radii, values, dim: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    positions = np.asarray(positions, dtype=np.float64).reshape(-1, dim)
    radii = np.broadcast_to(np.asarray(radii, dtype=np.float64), (len(positions),))
    values = np.broadcast_to(np.asarray(values, dtype=np.float64), (len(positions),))
    return positions, radii, values


# --------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------

def snapshot_2d(path: str | os.PathLike, positions, radii, values, lo, hi, cmap: str = "viridis",
                label: str = "speed [m/s]", walls: Sequence | None = None, size: int = 800,
                vmin: float | None = None, vmax: float | None = None, title: str = "",
                bodies=None) -> Image.Image:
    """Disks coloured by ``values``, written to ``path`` as PNG.

    ``walls`` are (k, 2) vertex arrays drawn as polylines (a segment has k=2).
    ``bodies``: a body index per disk (``World.clump_of``: -1 for a free disk); the
    pebbles of one clump are drawn as one outlined shape.
    ``vmin``/``vmax`` fix the colour range (default: range of ``values``),
    which keeps colours comparable across a time series. Returns the image.
    """
    positions, radii, values = _check_particles(positions, radii, values, 2)
    frame = snapshot_frame(lo, hi, size)
    colors, value_range = _colors_for(values, vmin, vmax, cmap)
    wall_lines = [np.asarray(w, dtype=np.float64).reshape(-1, 2) for w in walls or []]
    return _render(path, frame, positions, radii, colors, value_range, cmap, label, title, wall_lines,
                   bodies)


def _slice_selection(depth: np.ndarray, radii: np.ndarray, at: float, thickness: float | None):
    """Spheres crossing the slab ``at ± thickness/2`` and their largest cut radius."""
    half = 0.0 if thickness is None else 0.5 * thickness
    gap = np.maximum(np.abs(depth - at) - half, 0.0)
    crossing = gap < radii
    cut = np.sqrt(np.maximum(radii ** 2 - gap ** 2, 0.0))
    return crossing, cut


def snapshot_3d(path: str | os.PathLike, positions, radii, values, lo, hi, view: str = "xz",
                mode: str = "projection", slice_at: float | None = None,
                slice_thickness: float | None = None, cmap: str = "viridis",
                label: str = "speed [m/s]", walls: Sequence | None = None, size: int = 800,
                vmin: float | None = None, vmax: float | None = None, title: str = "") -> Image.Image:
    """Spheres seen along a coordinate axis, written to ``path`` as PNG.

    ``view`` names the image axes ('xz': x right, z up, seen from -y).
    ``mode='projection'`` draws every sphere, far ones first;
    ``mode='slice'`` draws only spheres crossing the plane at ``slice_at``
    (default: middle of the domain along the depth axis), or the slab of
    ``slice_thickness`` around it, each at its cut-circle radius.
    ``walls`` are (k, 3) vertex arrays, projected onto the view.
    """
    if view not in VIEWS:
        raise ValueError(f"unknown view {view!r}; choose from {', '.join(VIEWS)}")
    if mode not in ("projection", "slice"):
        raise ValueError(f"unknown mode {mode!r}; choose 'projection' or 'slice'")
    positions, radii, values = _check_particles(positions, radii, values, 3)
    h, v, d, toward_viewer = VIEWS[view]
    lo3, hi3 = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    frame = snapshot_frame(lo3[[h, v]], hi3[[h, v]], size)
    colors, value_range = _colors_for(values, vmin, vmax, cmap)
    depth = positions[:, d]
    if mode == "slice":
        at = 0.5 * (lo3[d] + hi3[d]) if slice_at is None else float(slice_at)
        selected, drawn_radii = _slice_selection(depth, radii, at, slice_thickness)
    else:
        selected, drawn_radii = np.ones(len(positions), dtype=bool), radii
    index = np.flatnonzero(selected)
    index = index[np.argsort(toward_viewer * depth[index], kind="stable")]  # far first
    wall_lines = [np.asarray(w, dtype=np.float64).reshape(-1, 3)[:, [h, v]] for w in walls or []]
    return _render(path, frame, positions[index][:, [h, v]], drawn_radii[index], colors[index],
                   value_range, cmap, label, title, wall_lines)
