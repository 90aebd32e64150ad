"""compare() is `compare --json`, key for key and value for value."""

import math
import os

import numpy as np
import pytest

import phongref
from conftest import REFERENCE_SCENES, sphere_scene


@pytest.fixture(scope="module")
def images(tmp_path_factory):
    """A reference EXR (with coverage), a Phong rasterization of it as EXR
    and PNG, and a mask PNG (white in the left half)."""
    folder = tmp_path_factory.mktemp("compare")
    scene = phongref.Scene.from_toml(sphere_scene())
    reference = phongref.render(scene, shadows=False)
    phong = phongref.raster(scene, "phong")
    paths = {name: folder / name for name in ["ref.exr", "phong.exr", "phong.png", "mask.png"]}
    phongref.write_exr(paths["ref.exr"], reference)
    phongref.write_exr(paths["phong.exr"], phong)
    phongref.write_png(paths["phong.png"], phong)
    mask = np.zeros_like(reference[..., :3])
    mask[:, : mask.shape[1] // 2] = 1.0
    phongref.write_png(paths["mask.png"], mask)
    return paths


CASES = [
    ({}, []),
    ({"fail": 0.02, "failpercent": 0.5, "warn": 0.005}, ["--fail", "0.02", "--failpercent", "0.5", "--warn", "0.005"]),
    ({"hardfail": 1e-9, "allowfailures": 3}, ["--hardfail", "1e-9", "--allowfailures", "3"]),
    ({"warnpercent": 10, "hardwarn": 0.5}, ["--warnpercent", "10", "--hardwarn", "0.5"]),
    ({"fail_above": {"rmse": 1e-6, "flip_mean": 0.5}}, ["--fail-above", "rmse=1e-6", "--fail-above", "flip_mean=0.5"]),
    ({"fail_above": "mae=0.5", "fail_below": {"psnr": 99}}, ["--fail-above", "mae=0.5", "--fail-below", "psnr=99"]),
    ({"mask": "coverage"}, ["--mask"]),
    ({"flip_ppd": 30.0}, ["--flip-ppd", "30"]),
]


@pytest.mark.parametrize("keywords, flags", CASES, ids=lambda c: str(c))
def test_the_dict_is_compare_json(keywords, flags, images, cli_json):
    ref, phong = images["ref.exr"], images["phong.exr"]
    expected = cli_json("compare", ref, phong, *flags)
    got = phongref.compare(ref, phong, **keywords)
    assert list(got) == list(expected)
    assert got == expected


def test_a_mask_image_and_srgb_png_inputs(images, cli_json):
    ref, png, mask = images["ref.exr"], images["phong.png"], images["mask.png"]
    expected = cli_json("compare", ref, png, "--srgb", "--mask", mask)
    got = phongref.compare(ref, png, srgb=True, mask=mask)
    assert got == expected
    whole = phongref.compare(ref, png, srgb=True)
    assert got["pixels"] == whole["pixels"] // 2 and got != whole


def test_arrays_give_what_files_give(images):
    ref, phong = images["ref.exr"], images["phong.exr"]
    from_files = phongref.compare(ref, phong, fail=0.01, mask="coverage")
    a, b = phongref.read_image(ref), phongref.read_image(phong)
    assert phongref.compare(a, b, fail=0.01, mask="coverage") == from_files
    # float64 arrays are converted; three channels read as coverage 1.
    assert phongref.compare(a.astype(np.float64), b) == phongref.compare(a, b)
    three = phongref.compare(a[..., :3], b[..., :3])
    assert three == phongref.compare(a, b)


def test_metrics_against_numpy(images):
    a = phongref.read_image(images["ref.exr"])
    b = phongref.read_image(images["phong.exr"])
    got = phongref.compare(a, b)
    d = (b[..., :3].astype(np.float64) - a[..., :3].astype(np.float64))
    assert got["mae"] == pytest.approx(np.abs(d).mean(), rel=1e-9)
    assert got["rmse"] == pytest.approx(math.sqrt((d * d).mean()), rel=1e-9)
    assert got["max_abs"] == pytest.approx(np.abs(d).max(), rel=1e-6)
    assert got["psnr"] == pytest.approx(20 * math.log10(1 / got["rmse"]))
    assert got["pixels"] == a.shape[0] * a.shape[1]


def test_identical_images_have_an_infinite_psnr_float(images, cli_json):
    ref = images["ref.exr"]
    got = phongref.compare(ref, ref)
    assert cli_json("compare", ref, ref)["psnr"] == "inf"
    assert got["psnr"] == float("inf") and isinstance(got["psnr"], float)
    assert got["rmse"] == 0 and got["verdict"] == "PASS"


def test_a_failure_is_a_verdict_not_an_exception(images):
    got = phongref.compare(images["ref.exr"], images["phong.exr"], fail=0.0)
    assert got["verdict"] == "FAILURE" and got["over_fail"] > 0


def test_heatmap(images, tmp_path):
    out = tmp_path / "heat.png"
    phongref.compare(images["ref.exr"], images["phong.exr"], heatmap=out, heatmap_max=0.1)
    heat = phongref.read_image(out)
    assert heat.shape[0] >= 48 and heat[..., :3].max() > 0


@pytest.mark.parametrize(
    "keywords, words",
    [
        ({"fail_below": {"rmse": 0.1}}, "upper bound"),
        ({"fail_above": {"psnr": 40}}, "give it as fail_below"),
        ({"fail_above": "speed=3"}, "unknown metric"),
        ({"fail": -1.0}, "fail"),
        ({"failpercent": 200.0}, "failpercent"),
        ({"mask": "interior=x"}, "whole number"),
        ({"flip_ppd": 0.0}, "pixels per degree"),
        ({"heatmap_max": -1.0}, "heatmap_max"),
    ],
)
def test_bad_arguments_are_value_errors(keywords, words, images):
    with pytest.raises(ValueError, match=words):
        phongref.compare(images["ref.exr"], images["phong.exr"], **keywords)


def test_different_sizes_and_shapes(images):
    a = phongref.read_image(images["ref.exr"])
    with pytest.raises(ValueError, match="same size"):
        phongref.compare(a, a[1:])
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        phongref.compare(a, a[..., :2])
    with pytest.raises(ValueError, match=r"not \(\)"):
        phongref.compare(a, 3)
    with pytest.raises(TypeError, match="path or an array"):
        phongref.compare(a, {"not": "an image"})


def test_an_unreadable_image_is_an_input_error(tmp_path):
    bad = tmp_path / "bad.exr"
    bad.write_bytes(b"not an exr")
    with pytest.raises(phongref.InputError) as caught:
        phongref.compare(bad, bad)
    assert caught.value.file == str(bad)
    # The library reads images as inputs: a missing one is an InputError too.
    with pytest.raises(phongref.InputError, match="No such file") as caught:
        phongref.compare(tmp_path / "absent.exr", bad)
    assert caught.value.file == str(tmp_path / "absent.exr")


def test_the_heatmap_never_overwrites_an_input(images, tmp_path):
    """The heatmap may not be the reference, the image or the mask: not by
    name, nor through a symbolic or a hard link (the same file)."""
    before = {name: path.read_bytes() for name, path in images.items()}
    (tmp_path / "soft.png").symlink_to(images["phong.png"])
    os.link(images["mask.png"], tmp_path / "hard.png")
    cases = [
        (images["ref.exr"], {}),
        (images["phong.png"], {}),
        (tmp_path / "soft.png", {}),
        (tmp_path / "hard.png", {"mask": images["mask.png"]}),
    ]
    for heatmap, keywords in cases:
        with pytest.raises(ValueError, match="the output would overwrite the input"):
            phongref.compare(images["ref.exr"], images["phong.png"], heatmap=heatmap, **keywords)
    assert {name: path.read_bytes() for name, path in images.items()} == before
    # A mask word is no file: "coverage" beside the images is written.
    phongref.compare(images["ref.exr"], images["phong.png"], mask="coverage", heatmap=tmp_path / "h.png")
    assert (tmp_path / "h.png").stat().st_size > 0
