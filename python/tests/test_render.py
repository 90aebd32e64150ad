"""Renders and rasterizations from Python equal the command line's EXRs bit
for bit; the statistics are `render --json`'s."""

import numpy as np
import pytest

import phongref
from conftest import REFERENCE_SCENES, bits, sphere_scene


@pytest.mark.parametrize("path", REFERENCE_SCENES, ids=lambda p: p.stem)
def test_reference_scenes_equal_the_cli_exr(path, cli, tmp_path):
    exr = tmp_path / "cli.exr"
    cli("render", path, "-o", exr)
    image = phongref.render(phongref.load_scene(path))
    expected = phongref.read_image(exr)
    assert image.shape == (expected.shape[0], expected.shape[1], 4)
    assert image.dtype == np.float32
    assert np.array_equal(bits(image), bits(expected))
    # A meaningful image: lit pixels and covered pixels.
    assert image[..., :3].max() > 0.05 and image[..., 3].max() == 1.0


OPTIONS = [
    ({"spp": 4}, ["--spp", "4"]),
    ({"light_samples": 4, "shadows": False}, ["--light-samples", "4", "--no-shadows"]),
    ({"precision": "f32", "threads": 1}, ["--precision", "f32", "--threads", "1"]),
    ({"tessellate": True}, ["--tessellate"]),
]


@pytest.mark.parametrize("keywords, flags", OPTIONS, ids=lambda o: str(o))
def test_options_are_the_cli_flags(keywords, flags, cli, tmp_path):
    path = next(p for p in REFERENCE_SCENES if p.stem == "every_light")
    exr = tmp_path / "cli.exr"
    cli("render", path, "-o", exr, *flags)
    image = phongref.render(phongref.load_scene(path), **keywords)
    assert np.array_equal(bits(image), bits(phongref.read_image(exr)))


def test_options_change_the_image():
    scene = phongref.Scene.from_toml(sphere_scene(), base_dir=".")
    plain = phongref.render(scene)
    assert not np.array_equal(plain, phongref.render(scene, shadows=False))
    assert not np.array_equal(plain, phongref.render(scene, spp=4))
    unshadowed = phongref.Scene.from_toml(sphere_scene(shadows=False))
    # shadows=True turns on what the scene turned off.
    assert np.array_equal(bits(phongref.render(unshadowed, shadows=True)), bits(plain))


def test_stats_are_render_json(cli_json, tmp_path):
    path = REFERENCE_SCENES[0]
    expected = cli_json("render", path, "-o", tmp_path / "cli.exr")
    image, stats = phongref.render(phongref.load_scene(path), return_stats=True)
    assert list(stats) == list(expected)
    for key in ("primary_rays", "shadow_rays", "nan_values", "saturated_values"):
        assert stats[key] == expected[key], key
    h, w, _ = image.shape
    assert stats["primary_rays"] == w * h
    assert stats["render_s"] > 0
    rays = stats["primary_rays"] + stats["shadow_rays"]
    assert stats["mrays"] == pytest.approx(rays / stats["render_s"] / 1e6)
    assert phongref.render(phongref.load_scene(path), threads=2, return_stats=True)[1]["threads"] == 2


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong"])
def test_raster_equals_the_cli_exr(mode, cli, tmp_path):
    path = next(p for p in REFERENCE_SCENES if p.stem == "three_spheres")
    exr = tmp_path / "cli.exr"
    cli("raster", path, "--mode", mode, "-o", exr)
    image = phongref.raster(phongref.load_scene(path), mode)
    assert np.array_equal(bits(image), bits(phongref.read_image(exr)))


def test_phong_shading_is_the_ray_cast_of_its_triangles():
    """Phong shading evaluates the equation per pixel in f32: it equals the
    ray cast of the same tessellation to f32 rounding, while flat and
    Gouraud shading are far off (README's headline figures)."""
    scene = phongref.Scene.from_toml(sphere_scene())
    exact = phongref.render(scene, shadows=False)
    triangles = phongref.render(scene, shadows=False, tessellate=True)
    error = {m: np.abs(phongref.raster(scene, m) - exact)[..., :3].mean() for m in ["flat", "gouraud", "phong"]}
    assert np.abs(phongref.raster(scene, "phong") - triangles)[..., :3].mean() < 1e-6
    assert error["phong"] < 1e-4
    assert min(error["flat"], error["gouraud"]) > 100 * error["phong"]


def test_threads_do_not_change_the_bits():
    scene = phongref.Scene.from_toml(sphere_scene(spp=4))
    one = phongref.render(scene, threads=1)
    assert np.array_equal(bits(one), bits(phongref.render(scene, threads=2)))
    assert np.array_equal(bits(one), bits(phongref.render(scene, threads=3)))


def test_the_array_is_not_copied_after_rust():
    """A 1024 x 1024 render's array is a view of the buffer Rust filled:
    numpy does not own its data, and its base is the Rust container, not
    another array (which a copy or a reshaped temporary would be)."""
    scene = phongref.Scene.from_toml(sphere_scene(width=1024, height=1024))
    image = phongref.render(scene, shadows=False)
    assert image.shape == (1024, 1024, 4)
    assert image.flags.c_contiguous and image.flags.writeable
    assert not image.flags.owndata
    assert image.base is not None and not isinstance(image.base, np.ndarray)
    assert type(image.base).__name__ == "PySliceContainer"
    # The check can fail: a copy owns its data.
    assert np.copy(image).flags.owndata
