"""Scenes: to_dict() is `scene --json`; errors carry their location."""

import pytest

import phongref
from conftest import REFERENCE_SCENES, REPO, sphere_scene


@pytest.mark.parametrize("path", REFERENCE_SCENES, ids=lambda p: p.stem)
def test_to_dict_is_scene_json(path, cli_json):
    relative = path.relative_to(REPO)
    expected = cli_json("scene", relative)
    # The command line runs in the repository, so the same relative path.
    import os

    here = os.getcwd()
    os.chdir(REPO)
    try:
        got = phongref.load_scene(relative).to_dict()
    finally:
        os.chdir(here)
    assert list(got) == list(expected)
    assert got == expected


def test_from_toml_is_load_scene(tmp_path):
    text = sphere_scene(width=80, height=60)
    path = tmp_path / "s.toml"
    path.write_text(text)
    from_file = phongref.load_scene(path)
    from_text = phongref.Scene.from_toml(text, base_dir=tmp_path)
    a, b = from_file.to_dict(), from_text.to_dict()
    assert a.pop("scene") == str(path)
    assert b.pop("scene") == str(tmp_path / "<string>")
    assert a == b
    assert (from_text.width, from_text.height) == (80, 60)
    assert from_text.sha256 == from_file.sha256
    assert a["camera"]["width"] == 80 and len(a["lights"]) == 1


def test_a_bad_key_names_file_line_and_key(tmp_path):
    text = sphere_scene().replace("shininess = 24.0", "shininess = -1.0")
    line = 1 + text[: text.index("shininess = -1.0")].count("\n")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(phongref.SceneError) as caught:
        phongref.load_scene(path)
    e = caught.value
    assert (e.file, e.line, e.key) == (str(path), line, "material[0].shininess")
    assert isinstance(e, ValueError) and isinstance(e, phongref.InputError)
    assert str(e).startswith(f"{path}:{line}: `material[0].shininess`: ")
    assert e.message in str(e)


def test_a_syntax_error_names_the_line_of_the_text():
    with pytest.raises(phongref.SceneError) as caught:
        phongref.Scene.from_toml("[camera]\nwidth = = 3\n")
    assert (caught.value.file, caught.value.line, caught.value.key) == ("<string>", 2, None)


def test_a_missing_mesh_is_an_error_of_the_scene(tmp_path):
    text = sphere_scene() + '\n[[object]]\nmesh = "nowhere.obj"\n'
    with pytest.raises((phongref.SceneError, OSError)) as caught:
        phongref.Scene.from_toml(text, base_dir=tmp_path)
    assert "nowhere.obj" in str(caught.value)


def test_a_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError) as caught:
        phongref.load_scene(tmp_path / "absent.toml")
    assert caught.value.filename == str(tmp_path / "absent.toml")


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda s: phongref.render(s, spp=3), "square"),
        (lambda s: phongref.render(s, spp=-1), "spp"),
        (lambda s: phongref.render(s, light_samples=0), "light samples"),
        (lambda s: phongref.render(s, precision="f16"), "precision"),
        (lambda s: phongref.render(s, threads=0), "threads"),
        (lambda s: phongref.raster(s, "toon"), "mode"),
        (lambda s: phongref.raster(s, backend="gpu"), "backend"),
    ],
)
def test_bad_arguments_are_value_errors(call, words):
    scene = phongref.Scene.from_toml(sphere_scene())
    with pytest.raises(ValueError, match=words):
        call(scene)
