"""read_image, write_exr and write_png: phongref's files, as the command
line writes and reads them."""

import numpy as np
import pytest

import phongref
from conftest import REFERENCE_SCENES, bits


def test_exr_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(7)
    image = rng.normal(size=(5, 7, 4)).astype(np.float32)
    image[0, 0, 0] = np.float32(3.4e38)
    image[1, 1, 1] = -0.0
    path = tmp_path / "x.exr"
    phongref.write_exr(path, image, attributes=[("me:note", "hello")])
    back = phongref.read_image(path)
    assert np.array_equal(bits(back), bits(image))


def test_three_channels_read_back_with_coverage_one(tmp_path):
    rgb = np.linspace(0, 1, 2 * 3 * 3, dtype=np.float64).reshape(2, 3, 3)
    path = tmp_path / "rgb.exr"
    phongref.write_exr(path, rgb)
    back = phongref.read_image(path)
    assert np.array_equal(back[..., :3], rgb.astype(np.float32))
    assert np.all(back[..., 3] == 1.0)


def test_cli_exr_reads_as_the_render(cli, tmp_path):
    path = REFERENCE_SCENES[0]
    cli("render", path, "-o", tmp_path / "a.exr", "--png", tmp_path / "a.png")
    image = phongref.read_image(tmp_path / "a.exr")
    # The command line's PNG is floor(255 clamp(v) + 0.5) of the EXR's RGB.
    png = phongref.read_image(tmp_path / "a.png")
    expected = np.floor(255 * np.clip(image[..., :3], 0, 1) + 0.5) / 255
    assert np.array_equal(png[..., :3], expected.astype(np.float32))


def test_png_quantizes_and_srgb_round_trips(tmp_path):
    values = np.array([0.0, 0.2, 0.5, 1.0, 1.5, -1.0], dtype=np.float32)
    image = np.repeat(values[None, :, None], 3, axis=2)
    phongref.write_png(tmp_path / "q.png", image)
    got = phongref.read_image(tmp_path / "q.png")[0, :, 0]
    assert np.array_equal(got, (np.floor(255 * np.clip(values, 0, 1) + 0.5) / 255).astype(np.float32))
    phongref.write_png(tmp_path / "s.png", image, srgb=True)
    back = phongref.read_image(tmp_path / "s.png", srgb=True)[0, :, 0]
    assert np.allclose(back, np.clip(values, 0, 1), atol=0.01)
    assert not np.allclose(phongref.read_image(tmp_path / "s.png")[0, 1:3, 0], values[1:3], atol=0.05)


def test_a_failed_write_leaves_nothing(tmp_path):
    with pytest.raises(ValueError, match="directory"):
        phongref.write_exr(tmp_path, np.zeros((2, 2, 4)))
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        phongref.write_exr(tmp_path / "x.exr", np.zeros((2, 2)))
    assert list(tmp_path.iterdir()) == []
