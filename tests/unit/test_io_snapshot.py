"""PNG snapshots: layout, colours at particle centres, depth order, slices."""

import numpy as np
import pytest
from PIL import Image

from tidem.io.snapshot import COLORMAPS, apply_colormap, snapshot_2d, snapshot_3d, snapshot_frame

LOW = tuple(int(c) for c in COLORMAPS["viridis"][0])    # colour of the smallest value
HIGH = tuple(int(c) for c in COLORMAPS["viridis"][-1])  # colour of the largest value
WHITE = (255, 255, 255)


def pixel(image, frame, point):
    x, y = frame.to_pixels([point])[0]
    return image.getpixel((int(x), int(y)))


def test_colormap_endpoints_interpolation_and_nan():
    rgb = apply_colormap([0.0, 1.0, 0.5, np.nan, 2.0])
    assert tuple(rgb[0]) == LOW and tuple(rgb[1]) == HIGH and tuple(rgb[4]) == HIGH
    assert tuple(rgb[2]) == tuple(int(c) for c in COLORMAPS["viridis"][4])
    assert tuple(rgb[3]) == (160, 160, 160)
    with pytest.raises(ValueError, match="unknown colormap"):
        apply_colormap([0.5], "jet")


def test_frame_keeps_aspect_ratio_and_flips_y():
    frame = snapshot_frame([0, 0], [2, 1], size=400)
    assert (frame.width, frame.height) == (400, 200) and frame.scale == 200
    top_left, bottom_right = frame.to_pixels([[0, 1], [2, 0]])
    assert tuple(top_left) == (frame.left, frame.top)
    assert tuple(bottom_right) == (frame.left + 400, frame.top + 200)


def test_2d_snapshot_size_and_disk_colours(tmp_path):
    path = tmp_path / "snap.png"
    positions = np.array([[0.25, 0.25], [0.75, 0.75]])
    image = snapshot_2d(path, positions, [0.1, 0.1], [0.0, 2.0], [0, 0], [1, 1], size=200, title="step 10")
    frame = snapshot_frame([0, 0], [1, 1], size=200)
    on_disk = Image.open(path).convert("RGB")
    assert on_disk.size == image.size == frame.image_size
    assert pixel(on_disk, frame, (0.25, 0.25)) == LOW    # lower-left particle, smallest value
    assert pixel(on_disk, frame, (0.75, 0.75)) == HIGH   # upper-right particle: y axis points up
    assert pixel(on_disk, frame, (0.75, 0.25)) == WHITE  # empty space
    assert pixel(on_disk, frame, (0.5, 0.5)) == WHITE


def test_colour_bar_spans_the_map_top_to_bottom(tmp_path):
    frame = snapshot_frame([0, 0], [1, 1], size=200)
    image = snapshot_2d(tmp_path / "s.png", [[0.5, 0.5]], [0.1], [1.0], [0, 0], [1, 1], size=200)
    bar_x = frame.left + frame.width + 12 + 9
    bar_height = frame.image_size[1] - 12 - frame.top
    for row in (2, bar_height // 2, bar_height - 3):  # top = largest value
        expected = apply_colormap([1.0 - row / (bar_height - 1)])[0]
        assert image.getpixel((bar_x, frame.top + row)) == tuple(expected)


def test_walls_are_drawn_even_on_the_domain_boundary(tmp_path):
    frame = snapshot_frame([0, 0], [1, 1], size=100)
    image = snapshot_2d(tmp_path / "w.png", np.zeros((0, 2)), [], [], [0, 0], [1, 1],
                        walls=[np.array([[0, 0], [1, 0]])], size=100)
    x, y = frame.to_pixels([[0.5, 0.0]])[0]
    assert image.getpixel((int(x), int(y))) == (40, 40, 40)


def test_vmin_vmax_fix_the_colour_range(tmp_path):
    frame = snapshot_frame([0, 0], [1, 1], size=100)
    image = snapshot_2d(tmp_path / "v.png", [[0.5, 0.5]], [0.2], [5.0], [0, 0], [1, 1], vmin=0, vmax=10, size=100)
    assert pixel(image, frame, (0.5, 0.5)) == tuple(apply_colormap([0.5])[0])


def test_3d_projection_draws_near_spheres_over_far_ones(tmp_path):
    # Same x and z; y differs. The 'xz' view looks from -y, so y=0.2 is nearer.
    positions = np.array([[0.5, 0.2, 0.5], [0.5, 0.8, 0.5]])
    for order in ([0, 1], [1, 0]):
        image = snapshot_3d(tmp_path / "p.png", positions[order], [0.2, 0.2], np.array([0.0, 1.0])[order],
                            [0, 0, 0], [1, 1, 1], view="xz", size=100)
        assert pixel(image, snapshot_frame([0, 0], [1, 1], 100), (0.5, 0.5)) == LOW
    image = snapshot_3d(tmp_path / "p.png", positions, [0.2, 0.2], [0.0, 1.0], [0, 0, 0], [1, 1, 1], view="yz", size=100)
    frame = snapshot_frame([0, 0], [1, 1], 100)
    assert pixel(image, frame, (0.2, 0.5)) == LOW and pixel(image, frame, (0.8, 0.5)) == HIGH


def test_3d_views_pick_the_right_axes(tmp_path):
    positions = np.array([[0.2, 0.5, 0.8]])
    image = snapshot_3d(tmp_path / "xy.png", positions, [0.05], [1.0], [0, 0, 0], [1, 1, 1], view="xy",
                        vmin=0.0, vmax=1.0, size=100)
    frame = snapshot_frame([0, 0], [1, 1], 100)
    assert pixel(image, frame, (0.2, 0.5)) == HIGH  # (x, y) of the sphere
    assert pixel(image, frame, (0.2, 0.8)) == WHITE
    with pytest.raises(ValueError, match="unknown view"):
        snapshot_3d(tmp_path / "bad.png", positions, [0.05], [1.0], [0, 0, 0], [1, 1, 1], view="zx")


def test_slice_keeps_only_crossing_spheres_at_cut_radius(tmp_path):
    # Slice plane y=0.5 (domain middle). Sphere A is centred on it, B is 0.15 away
    # with radius 0.2 (cut radius sqrt(0.04-0.0225)=0.132), C misses it.
    positions = np.array([[0.25, 0.5, 0.5], [0.75, 0.65, 0.5], [0.5, 0.9, 0.2]])
    image = snapshot_3d(tmp_path / "s.png", positions, [0.2, 0.2, 0.2], [0.0, 1.0, 0.5],
                        [0, 0, 0], [1, 1, 1], view="xz", mode="slice", size=200)
    frame = snapshot_frame([0, 0], [1, 1], 200)
    assert pixel(image, frame, (0.25, 0.5)) == LOW
    assert pixel(image, frame, (0.25 + 0.18, 0.5)) == LOW       # full radius for A
    assert pixel(image, frame, (0.75 + 0.10, 0.5)) == HIGH      # inside B's cut circle
    assert pixel(image, frame, (0.75 + 0.17, 0.5)) == WHITE     # outside it, inside B's full radius
    assert pixel(image, frame, (0.5, 0.2)) == WHITE             # C is not drawn
    thick = snapshot_3d(tmp_path / "t.png", positions, [0.2, 0.2, 0.2], [0.0, 1.0, 0.5], [0, 0, 0], [1, 1, 1],
                        mode="slice", slice_at=0.9, slice_thickness=0.1, size=200)
    assert pixel(thick, frame, (0.5, 0.2)) != WHITE and pixel(thick, frame, (0.25, 0.5)) == WHITE


def test_many_particles_render_quickly(tmp_path):
    rng = np.random.default_rng(0)
    n = 10000
    image = snapshot_3d(tmp_path / "many.png", rng.random((n, 3)), np.full(n, 0.004), rng.random(n),
                        [0, 0, 0], [1, 1, 1], size=400)
    colours = np.asarray(image)[40:400, 20:400].reshape(-1, 3)
    assert len(np.unique(colours, axis=0)) > 50  # a real picture, not a blank canvas


def test_pebbles_of_one_body_are_drawn_as_one_shape(tmp_path):
    # two overlapping disks: the second one's outline crosses the first (at x = 0.6 -
    # 0.15 on the axis), unless they are one body (a clump), whose union only is outlined
    x = np.array([[0.4, 0.5], [0.6, 0.5]])
    frame = snapshot_frame([0, 0], [1, 1], size=400)
    apart = snapshot_2d(tmp_path / "a.png", x, 0.15, 1.0, [0, 0], [1, 1], size=400)
    clump = snapshot_2d(tmp_path / "c.png", x, 0.15, 1.0, [0, 0], [1, 1], size=400, bodies=[3, 3])
    free = snapshot_2d(tmp_path / "f.png", x, 0.15, 1.0, [0, 0], [1, 1], size=400, bodies=[-1, -1])
    fill = pixel(apart, frame, (0.4, 0.5))
    assert pixel(apart, frame, (0.45, 0.5)) != fill and pixel(free, frame, (0.45, 0.5)) != fill
    assert pixel(clump, frame, (0.45, 0.5)) == fill
    for image in (apart, clump):          # centres filled, the outer outline drawn
        assert pixel(image, frame, (0.4, 0.5)) == pixel(image, frame, (0.6, 0.5)) == fill
        assert pixel(image, frame, (0.25, 0.5)) not in (fill, WHITE)
