"""map_server maps: loading by map_server's rules, saving, and clear errors on bad input."""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import sievemcl
from sievemcl import MapError, OccupancyGrid


def read_pgm(path: Path) -> np.ndarray:
    """An independent binary-PGM (P5, maxval ≤ 255) reader: header tokens, then raw bytes."""
    raw = path.read_bytes()
    tokens: list[bytes] = []
    i = 0
    while len(tokens) < 4:
        if raw[i : i + 1] == b"#":
            i = raw.index(b"\n", i) + 1
        elif raw[i : i + 1].isspace():
            i += 1
        else:
            j = i
            while not raw[j : j + 1].isspace():
                j += 1
            tokens.append(raw[i:j])
            i = j
    assert tokens[0] == b"P5" and int(tokens[3]) <= 255
    w, h = int(tokens[1]), int(tokens[2])
    return np.frombuffer(raw[i + 1 : i + 1 + w * h], dtype=np.uint8).reshape(h, w)


def write_yaml(tmp: Path, image_file: str, **over: object) -> Path:
    meta: dict[str, object] = {
        "image": image_file,
        "resolution": 0.05,
        "origin": [0.0, 0.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    meta.update(over)
    lines = [f"{k}: {v}" for k, v in meta.items() if v is not None]
    p = tmp / "map.yaml"
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.mark.parametrize(
    "name", ["tb3_sandbox", "turtlebot3_world", "warehouse", "willow-full-0.05"]
)
def test_shared_maps_counts_follow_map_server_rules(
    shared_file: Callable[[str], Path], name: str
) -> None:
    import yaml

    map_yaml = shared_file(f"maps/{name}.yaml")
    meta = yaml.safe_load(map_yaml.read_text())
    pixels = read_pgm(shared_file(f"maps/{meta['image']}")).astype(np.int64)
    # Grey PGM, negate 0: occ = (255 − p)/255. Occupied iff occ > t_occ ⇔ p < 255·(1 − t_occ);
    # free iff occ < t_free ⇔ p > 255·(1 − t_free). With t_occ = 0.65: p < 89.25, i.e. p ≤ 89.
    # With t_free = 0.196: p > 205.02, i.e. p ≥ 206 (so map_saver's unknown grey 205 stays
    # unknown); with warehouse's t_free = 0.1: p > 229.5, i.e. p ≥ 230.
    occupied_max = {0.65: 89}[meta["occupied_thresh"]]
    free_min = {0.196: 206, 0.1: 230}[meta["free_thresh"]]
    expected = (
        int((pixels >= free_min).sum()),
        int((pixels <= occupied_max).sum()),
        int(((pixels > occupied_max) & (pixels < free_min)).sum()),
    )
    grid = OccupancyGrid.from_yaml(map_yaml)
    assert grid.class_counts() == expected
    assert grid.shape == pixels.shape
    assert grid.resolution == meta["resolution"]
    assert grid.origin == tuple(float(v) for v in meta["origin"])
    # Row 0 of the grid is the bottom image row.
    np.testing.assert_array_equal(grid.data[0] == 100, pixels[-1] <= occupied_max)
    np.testing.assert_array_equal(grid.data[-1] == 0, pixels[0] >= free_min)


def test_warehouse_quirk_205_is_unknown_with_low_free_thresh(
    shared_file: Callable[[str], Path],
) -> None:
    grid = OccupancyGrid.from_yaml(shared_file("maps/warehouse.yaml"))
    pixels = read_pgm(shared_file("maps/warehouse.pgm"))[::-1]
    assert (grid.data[pixels == 205] == -1).all()
    assert (grid.data[pixels == 254] == 0).all()


def test_constructor_and_properties() -> None:
    data = np.zeros((3, 4), dtype=np.int8)
    data[0, 1] = 100
    g = OccupancyGrid(data, 0.1, origin=(1.0, 2.0, 0.0))
    assert (g.width, g.height, g.resolution, g.origin) == (4, 3, 0.1, (1.0, 2.0, 0.0))
    np.testing.assert_array_equal(g.data, data)
    assert g.class_counts() == (11, 1, 0)
    assert isinstance(g, sievemcl._core.OccupancyGrid)
    # Cell (col, row) centre at origin ⊕ ((col + 0.5)·res, (row + 0.5)·res).
    assert g.cell_to_world(1, 0) == pytest.approx((1.15, 2.05))
    assert g.world_to_cell(1.15, 2.05) == (1, 0)
    np.testing.assert_allclose(g.cells_to_world([[1, 0], [3, 2]]), [[1.15, 2.05], [1.35, 2.25]])
    np.testing.assert_array_equal(g.world_to_cells([[1.15, 2.05], [0.99, 2.0]]), [[1, 0], [-1, 0]])


def test_constructor_converts_integer_arrays_and_rejects_the_rest() -> None:
    g = OccupancyGrid([[0, 100], [-1, 50]], 0.1)
    np.testing.assert_array_equal(g.data, np.array([[0, 100], [-1, 50]], np.int8))
    assert g.data.dtype == np.int8
    with pytest.raises(MapError, match="integer"):
        OccupancyGrid(np.zeros((2, 2)), 0.1)
    with pytest.raises(MapError, match="dimensions"):
        OccupancyGrid(np.zeros(3, np.int8), 0.1)
    with pytest.raises(MapError, match="-1..=100"):
        OccupancyGrid(np.array([[0, 200]], np.int16), 0.1)


def test_rotated_origin() -> None:
    g = OccupancyGrid(np.zeros((2, 2), np.int8), 1.0, origin=(0.0, 0.0, math.pi / 2))
    # Grid +x is the map's +y: cell (1, 0) centre at R(90°)·(1.5, 0.5) = (−0.5, 1.5).
    assert g.cell_to_world(1, 0) == pytest.approx((-0.5, 1.5))
    np.testing.assert_allclose(g.cells_to_world([[1, 0]]), [[-0.5, 1.5]], atol=1e-12)
    assert g.world_to_cell(-0.5, 1.5) == (1, 0)


@pytest.mark.parametrize(
    ("data", "res", "origin", "field"),
    [
        (np.zeros((2, 2), np.int8), 0.0, (0, 0, 0), "resolution"),
        (np.zeros((2, 2), np.int8), -1.0, (0, 0, 0), "resolution"),
        (np.zeros((2, 2), np.int8), 0.1, (math.nan, 0, 0), "origin"),
        (np.full((2, 2), 101, np.int8), 0.1, (0, 0, 0), "data"),
        (np.zeros((0, 2), np.int8), 0.1, (0, 0, 0), "data"),
    ],
)
def test_constructor_errors(data: np.ndarray, res: float, origin: tuple, field: str) -> None:
    with pytest.raises(MapError, match=field):
        OccupancyGrid(data, res, origin)
    assert issubclass(MapError, ValueError) and issubclass(MapError, sievemcl.SievemclError)


def test_round_trip_trinary_and_raw(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    tri = rng.choice(np.array([-1, 0, 100], np.int8), size=(7, 9))
    for fmt in ("pgm", "png"):
        g = OccupancyGrid(tri, 0.05, (-1.5, 2.25, 0.3))
        img = g.to_yaml(tmp_path / f"tri_{fmt}.yaml", image_format=fmt)
        assert img.suffix == "." + fmt
        back = OccupancyGrid.from_yaml(tmp_path / f"tri_{fmt}.yaml")
        np.testing.assert_array_equal(back.data, tri)
        assert back.origin == g.origin and back.resolution == g.resolution
    # Arbitrary values (scale-mode maps) round-trip through raw mode.
    scale = rng.integers(-1, 101, size=(5, 6)).astype(np.int8)
    g = OccupancyGrid(scale, 0.1)
    g.to_yaml(tmp_path / "scale.yaml")
    assert "mode: raw" in (tmp_path / "scale.yaml").read_text()
    np.testing.assert_array_equal(OccupancyGrid.from_yaml(tmp_path / "scale.yaml").data, scale)
    assert not list(tmp_path.glob(".*")), "temporary files left behind"


def test_to_yaml_bad_format(tmp_path: Path) -> None:
    g = OccupancyGrid(np.zeros((2, 2), np.int8), 0.1)
    with pytest.raises(MapError, match="image_format"):
        g.to_yaml(tmp_path / "m.yaml", image_format="bmp")


def _save(tmp: Path, arr: np.ndarray, mode: str, name: str = "m.png") -> str:
    Image.fromarray(arr, mode=mode).save(tmp / name)
    return name


def test_modes_on_grey_pixels(tmp_path: Path) -> None:
    # Pixels top row first. occ = (255 − p)/255: 0 → 1.0, 60 → 0.765, 150 → 0.412, 200 → 0.216,
    # 230 → 0.098, 255 → 0.
    row = np.array([[0, 60, 150, 200, 230, 255]], np.uint8)
    name = _save(tmp_path, row, "L")
    tri = OccupancyGrid.from_yaml(write_yaml(tmp_path, name)).data
    np.testing.assert_array_equal(tri, [[100, 100, -1, -1, 0, 0]])
    # Scale: between the thresholds rint(100·(occ − 0.196)/(0.65 − 0.196)):
    # 150 → rint(100·(0.41176 − 0.196)/0.454) = rint(47.53) = 48; 200 → rint(4.41) = 4.
    sc = OccupancyGrid.from_yaml(write_yaml(tmp_path, name, mode="scale")).data
    np.testing.assert_array_equal(sc, [[100, 100, 48, 4, 0, 0]])
    # Raw: the pixel value itself if in 0..100, else unknown.
    raw = OccupancyGrid.from_yaml(write_yaml(tmp_path, name, mode="raw")).data
    np.testing.assert_array_equal(raw, [[0, 60, -1, -1, -1, -1]])
    # Negate: occ = p/255: 0 → 0 free, 60 → 0.235 unknown, 150 → 0.588 unknown, 200 → 0.784.
    neg = OccupancyGrid.from_yaml(write_yaml(tmp_path, name, negate=1)).data
    np.testing.assert_array_equal(neg, [[0, -1, -1, 100, 100, 100]])
    neg_bool = OccupancyGrid.from_yaml(write_yaml(tmp_path, name, negate="true")).data
    np.testing.assert_array_equal(neg_bool, neg)


def test_rows_are_flipped(tmp_path: Path) -> None:
    img = np.array([[0, 0], [255, 255]], np.uint8)  # black top row
    g = OccupancyGrid.from_yaml(write_yaml(tmp_path, _save(tmp_path, img, "L")))
    np.testing.assert_array_equal(g.data, [[0, 0], [100, 100]])


def test_colour_and_alpha(tmp_path: Path) -> None:
    # RGB: mean of channels. (255, 0, 0) → mean 85 → occ 0.667 > 0.65 → occupied;
    # (255, 255, 0) → mean 170 → occ 0.333 → unknown; (255, 255, 255) → free.
    rgb = np.array([[[255, 0, 0], [255, 255, 0], [255, 255, 255]]], np.uint8)
    g = OccupancyGrid.from_yaml(write_yaml(tmp_path, _save(tmp_path, rgb, "RGB")))
    np.testing.assert_array_equal(g.data, [[100, -1, 0]])
    # RGBA, trinary: alpha averaged in. White transparent: (255·3 + 0)/4 = 191.25 → occ 0.25 →
    # unknown; black opaque: 63.75 → occ 0.75 → occupied; white opaque → free.
    rgba = np.array([[[255, 255, 255, 0], [0, 0, 0, 255], [255, 255, 255, 255]]], np.uint8)
    name = _save(tmp_path, rgba, "RGBA", "a.png")
    np.testing.assert_array_equal(
        OccupancyGrid.from_yaml(write_yaml(tmp_path, name)).data, [[-1, 100, 0]]
    )
    # Scale mode: any transparency is unknown, alpha not averaged.
    np.testing.assert_array_equal(
        OccupancyGrid.from_yaml(write_yaml(tmp_path, name, mode="scale")).data, [[-1, 100, 0]]
    )
    # Grey + alpha, as three grey channels plus alpha: (3·255 + 0)/4 → unknown.
    la = np.array([[[255, 0], [255, 255]]], np.uint8)
    g = OccupancyGrid.from_yaml(write_yaml(tmp_path, _save(tmp_path, la, "LA", "la.png")))
    np.testing.assert_array_equal(g.data, [[-1, 0]])
    # Palette images are expanded to their colours.
    pal = Image.fromarray(np.array([[0, 1]], np.uint8), mode="P")
    pal.putpalette([0, 0, 0, 255, 255, 255])
    pal.save(tmp_path / "p.png")
    np.testing.assert_array_equal(
        OccupancyGrid.from_yaml(write_yaml(tmp_path, "p.png")).data, [[100, 0]]
    )


def test_yaml_origin_yaw_and_absolute_image(tmp_path: Path) -> None:
    name = _save(tmp_path, np.full((2, 3), 255, np.uint8), "L")
    absolute = str((tmp_path / name).resolve())
    sub = tmp_path / "sub"
    sub.mkdir()
    p = write_yaml(sub, absolute, origin=[1.0, -2.0, 0.5])
    g = OccupancyGrid.from_yaml(p)
    assert g.origin == (1.0, -2.0, 0.5)


@pytest.mark.parametrize(
    ("over", "field"),
    [
        ({"image": None}, "image"),
        ({"resolution": None}, "resolution"),
        ({"origin": None}, "origin"),
        ({"negate": None}, "negate"),
        ({"occupied_thresh": None}, "occupied_thresh"),
        ({"free_thresh": None}, "free_thresh"),
        ({"resolution": 0}, "resolution"),
        ({"resolution": -0.05}, "resolution"),
        ({"resolution": "fine"}, "resolution"),
        ({"origin": "[0, 0]"}, "origin"),
        ({"origin": "[0, zero, 0]"}, "origin"),
        ({"negate": 2}, "negate"),
        ({"occupied_thresh": 1.5}, "occupied_thresh"),
        ({"free_thresh": -0.1}, "free_thresh"),
        ({"free_thresh": 0.7}, "free_thresh"),
        ({"mode": "fuzzy"}, "mode"),
        ({"image": "missing.pgm"}, "image"),
        ({"image": "[1, 2]"}, "image"),
    ],
)
def test_yaml_errors_name_file_and_field(tmp_path: Path, over: dict, field: str) -> None:
    _save(tmp_path, np.full((2, 2), 255, np.uint8), "L", "m.pgm")
    p = write_yaml(tmp_path, "m.pgm", **over)
    with pytest.raises(MapError) as info:
        OccupancyGrid.from_yaml(p)
    assert str(p) in str(info.value) or "missing.pgm" in str(info.value)
    assert field in str(info.value)


def test_missing_and_malformed_yaml(tmp_path: Path) -> None:
    with pytest.raises(MapError, match="not found"):
        OccupancyGrid.from_yaml(tmp_path / "nope.yaml")
    (tmp_path / "bad.yaml").write_text("image: [unclosed\n")
    with pytest.raises(MapError, match="bad.yaml"):
        OccupancyGrid.from_yaml(tmp_path / "bad.yaml")
    (tmp_path / "list.yaml").write_text("- 1\n- 2\n")
    with pytest.raises(MapError, match="mapping"):
        OccupancyGrid.from_yaml(tmp_path / "list.yaml")


def test_truncated_and_non_8bit_images(tmp_path: Path) -> None:
    full = tmp_path / "full.pgm"
    Image.fromarray(np.full((20, 20), 255, np.uint8), mode="L").save(full)
    (tmp_path / "trunc.pgm").write_bytes(full.read_bytes()[:-50])
    with pytest.raises(MapError, match="image"):
        OccupancyGrid.from_yaml(write_yaml(tmp_path, "trunc.pgm"))
    (tmp_path / "garbage.pgm").write_bytes(b"this is not an image")
    with pytest.raises(MapError, match="image"):
        OccupancyGrid.from_yaml(write_yaml(tmp_path, "garbage.pgm"))
    # A 16-bit PGM (maxval 65535) and a 16-bit PNG.
    (tmp_path / "deep.pgm").write_bytes(b"P5\n2 2\n65535\n" + b"\xff\xff" * 4)
    with pytest.raises(MapError, match="8-bit"):
        OccupancyGrid.from_yaml(write_yaml(tmp_path, "deep.pgm"))
    Image.fromarray(np.full((2, 2), 60000, np.uint16)).save(tmp_path / "deep.png")
    with pytest.raises(MapError, match="8-bit"):
        OccupancyGrid.from_yaml(write_yaml(tmp_path, "deep.png"))


def test_an_image_header_too_large_is_refused_before_decoding(tmp_path: Path) -> None:
    # A PGM header declaring 100000 × 100000 pixels (PIL raised DecompressionBombError, not a
    # MapError); refused from the header alone, without reading the (missing) pixels.
    for w, h in [(100000, 100000), (12000, 12000)]:
        pgm = tmp_path / "bomb.pgm"
        pgm.write_bytes(f"P5\n{w} {h}\n255\n".encode() + b"\x00" * 1000)
        (tmp_path / "bomb.yaml").write_text(
            "image: bomb.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
        )
        with pytest.raises(MapError, match=r"bomb\.pgm: field `image`.*over the limit"):
            OccupancyGrid.from_yaml(tmp_path / "bomb.yaml")


def test_numbers_written_without_a_dot_are_numbers(tmp_path: Path) -> None:
    # `resolution: 5e-2` is a string to PyYAML and a number to map_server.
    name = _save(tmp_path, np.full((2, 3), 255, np.uint8), "L")
    p = tmp_path / "m.yaml"
    p.write_text(
        f"image: {name}\nresolution: 5e-2\norigin: [1e1, -2e0, 0]\nnegate: 0\n"
        "occupied_thresh: 65e-2\nfree_thresh: 1.96e-1\n"
    )
    g = OccupancyGrid.from_yaml(p)
    assert g.resolution == 0.05 and g.origin == (10.0, -2.0, 0.0)


# --- issue 28 ---------------------------------------------------------------------------------


def test_a_duplicate_map_key_is_refused_naming_both_lines(tmp_path: Path) -> None:
    """`resolution: 0.05` then `resolution: 5` loaded a 5 m grid (issue 28, 8)."""
    _save(tmp_path, np.full((2, 2), 255, np.uint8), "L", "m.pgm")
    p = write_yaml(tmp_path, "m.pgm")
    p.write_text(p.read_text() + "resolution: 5\n")
    first = next(i for i, ln in enumerate(p.read_text().splitlines(), 1) if "resolution" in ln)
    last = len(p.read_text().splitlines())
    with pytest.raises(MapError, match=rf"map\.yaml.*`resolution`.*lines {first} and {last}"):
        OccupancyGrid.from_yaml(p)


def test_an_image_that_is_not_a_regular_file_is_named_for_what_it_is(tmp_path: Path) -> None:
    """An image that is a directory, a FIFO or /dev/zero read "not found" (issue 28, 12), and a
    map YAML linking to /dev/zero read until memory ran out (13)."""
    import os

    os.mkfifo(tmp_path / "fifo.pgm")
    (tmp_path / "dir.pgm").mkdir()
    for image, what in (
        ("dir.pgm", "is a directory"),
        ("fifo.pgm", "is a FIFO"),
        ("/dev/zero", "is a character device"),
        ("missing.pgm", "not found"),
    ):
        p = write_yaml(tmp_path, image)
        with pytest.raises(MapError, match=f"field `image`.*{what}") as info:
            OccupancyGrid.from_yaml(p)
        assert str(p) in str(info.value)
    link = tmp_path / "zero.yaml"
    link.symlink_to("/dev/zero")
    for p, what in ((link, "character device"), (tmp_path / "dir.pgm", "directory")):
        with pytest.raises(MapError, match=f"{what}.*expected a regular file"):
            OccupancyGrid.from_yaml(p)
    from sievemcl.files import MAX_TEXT_FILE_BYTES

    big = write_yaml(tmp_path, "m.pgm")
    with open(big, "a") as f:
        f.write("# padding\n" * (MAX_TEXT_FILE_BYTES // 10 + 1))
    with pytest.raises(MapError, match="larger than"):
        OccupancyGrid.from_yaml(big)
    # Nothing is made beside a device: the image would go there.
    with pytest.raises(sievemcl.ArgumentError, match="not a regular file"):
        OccupancyGrid(np.zeros((3, 3), np.int8), 0.1).to_yaml("/dev/null")
    assert not os.path.lexists("/dev/null.pgm")
