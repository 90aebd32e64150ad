"""Shared fixtures: the repository, the phongref command line to check the
package against, and scene text for tests that need a scene of their own.

The command line is $PHONGREF_BIN, else the repository's
target/debug/phongref (built by `cargo build` or `cargo test` in the
repository root)."""

import json
import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
REFERENCE_SCENES = sorted((REPO / "reference").glob("*.toml"))


def _binary() -> Path:
    given = os.environ.get("PHONGREF_BIN")
    path = Path(given) if given else REPO / "target" / "debug" / "phongref"
    if not path.is_file():
        pytest.exit(
            f"the phongref command line is not at {path}: run `cargo build` in "
            f"{REPO} or set PHONGREF_BIN",
            returncode=3,
        )
    return path


@pytest.fixture(scope="session")
def cli():
    """Runs the command line; returns the finished process (text output)."""
    binary = _binary()

    def run(*args, check=True):
        done = subprocess.run(
            [str(binary), *map(str, args)], capture_output=True, text=True, cwd=REPO
        )
        if check and done.returncode not in (0, 1):
            raise AssertionError(f"phongref {args} failed ({done.returncode}): {done.stderr}")
        return done

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    """Runs the command line with --json and parses what it prints."""

    def run(*args):
        return json.loads(cli(*args, "--json").stdout)

    return run


def sphere_scene(width=64, height=48, spp=1, lights="", shadows=True):
    """Scene text: a sphere over a plane under a point light (plus
    `lights`, more [[light]] tables), seen from the front."""
    return f"""
[camera]
eye = [0.0, 1.0, 5.0]
look_at = [0.0, 0.5, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 40.0
width = {width}
height = {height}
near = 0.1
far = 100.0

[render]
model = "blinn"
ambient = [0.1, 0.1, 0.1]
samples_per_pixel = {spp}
shadows = {str(shadows).lower()}

[[light]]
kind = "point"
position = [2.0, 4.0, 3.0]
{lights}

[[material]]
name = "clay"
kd = [0.7, 0.5, 0.3]
ks = [0.3, 0.3, 0.3]
shininess = 24.0

[[object]]
shape = "sphere"
center = [0.0, 0.6, 0.0]
radius = 0.6
material = "clay"

[[object]]
shape = "plane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = [6.0, 6.0]
material = "clay"
"""


def bits(image):
    """The array's float32 bit patterns: equal bits, equal images (NaN
    included)."""
    import numpy as np

    return np.ascontiguousarray(image, dtype=np.float32).view(np.uint32)
