"""`swarm-render` draws a recorded run (real processes, own ROS domain) and the comparison.

The bag comes from a real run recorded by the recorder (test_bag.record_run); the pictures
are checked for their pixel size, for not being blank, and for the colours of the leaders
and of the Steiner tree at the disconnection.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from PIL import Image
from test_bag import module_domain, record_run

from swarm_eval import render
from swarm_eval.steiner import steiner_tree

pytestmark = pytest.mark.timeout(120)

DOMAIN_OFFSET = 53
SNAPSHOT_PIXELS = tuple(round(s * render.SNAPSHOT_DPI) for s in render.SNAPSHOT_SIZE)
ANIMATION_PIXELS = tuple(round(s * render.ANIMATION_DPI) for s in render.ANIMATION_SIZE)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory, ros_domain_id) -> tuple[Path, list[Path]]:
    """A recorded run and what `swarm-render` made of it (times past the end: last frame)."""
    directory = tmp_path_factory.mktemp("render")
    run = record_run(directory, module_domain(ros_domain_id, DOMAIN_OFFSET))
    out = directory / "pictures"
    done = subprocess.run(
        ["swarm-render", str(run.bag), "--times", "2,1000", "--out", str(out), "--every", "20"],
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert done.returncode == 0, done.stderr
    return run.bag, [Path(line) for line in done.stdout.split()]


def pixels_of(image: np.ndarray, colour: str) -> int:
    """Pixels of exactly this colour in an (h, w, 3) uint8 image."""
    rgb = np.round(np.array(to_rgb(colour)) * 255).astype(np.uint8)
    return int((image == rgb).all(axis=-1).sum())


def rgb(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"))


def test_snapshots_show_the_swarm(rendered):
    _, paths = rendered
    snapshots = [p for p in paths if p.suffix == ".png"]
    assert len(snapshots) == 2 and all(p.is_file() for p in snapshots)
    for path in snapshots:
        assert Image.open(path).size == SNAPSHOT_PIXELS
        image = rgb(path)
        assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50, f"{path} looks blank"
        assert pixels_of(image, render.LEADER) > 30, f"no leader colour in {path}"
        assert pixels_of(image, render.ROBOT) > 30, f"no robots in {path}"


def test_last_frame_shows_the_steiner_tree(rendered):
    _, paths = rendered
    first, last = sorted(p for p in paths if p.suffix == ".png")
    assert pixels_of(rgb(last), render.STEINER) > 30
    assert pixels_of(rgb(first), render.STEINER) == 0


def test_animation_has_frames(rendered):
    _, paths = rendered
    (gif,) = [p for p in paths if p.suffix == ".gif"]
    image = Image.open(gif)
    assert image.size == ANIMATION_PIXELS
    assert image.n_frames > 1
    image.seek(image.n_frames - 1)
    assert image.info["duration"] == round(1000 * render.HOLD)


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="no ffmpeg")
def test_mp4_animation(rendered, tmp_path):
    bag, _ = rendered
    paths = render.render_bag(bag, tmp_path, times=[1.0], fps=10, every=50, mp4=True)
    assert paths[-1].suffix == ".mp4" and paths[-1].stat().st_size > 10_000


def test_draw_swarm_marks_everything():
    positions = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.2], [0.4, 0.8]])
    leaders = np.array([True, False, True, True])
    terminals = positions[leaders]
    fig = Figure()
    ax = fig.add_subplot()
    render.draw_swarm(
        ax,
        positions,
        (np.array([0, 1, 1, 2]), np.array([1, 0, 2, 1])),
        leaders,
        np.array([False, True, False, False]),
        np.array([[2.0, 2.0]]),
        steiner=(terminals, steiner_tree(terminals)),
        time=12.5,
        radius=0.05,
    )
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[:5] == ["robot", "boundary robot", "leader", "radio link", "failed robot"]
    assert labels[5].startswith("Steiner tree of")
    assert "t = 12.50 s" in [t.get_text() for t in ax.texts]
    assert ax.get_aspect() == 1.0 and ax.get_xlabel() == "x (m)"
    assert ax.get_xlim()[1] > 2.0, "failed robots are inside the view"


def test_comparison_figure(tmp_path):
    png, pdf = render.comparison_figure(tmp_path / "cmp", robots=30, leaders=2, times=(1.0, 4.0))
    width = round(render.PANEL_SIZE * 2 * 150)
    height = round((render.PANEL_SIZE * 3 + 0.8) * 150)
    assert Image.open(png).size == (width, height)
    assert pdf.stat().st_size > 0
    assert pixels_of(rgb(png), render.LEADER) > 30


def test_cli_needs_a_bag_or_comparison():
    done = subprocess.run(["swarm-render"], capture_output=True, text=True, timeout=30)
    assert done.returncode == 2 and "--comparison" in done.stderr
