"""`swarm-render` draws a recorded run (real processes, own ROS domain) and the comparison.

The bag comes from a real run recorded by the recorder (test_bag.record_run); the pictures
are checked for their pixel size, for not being blank, and for the colours of the leaders
and of the Steiner tree at the disconnection; the MP4, encoded by the ffmpeg that
imageio-ffmpeg ships (no skip: it needs nothing on the machine), for its frame count.
"""

from __future__ import annotations

import subprocess
from pathlib import Path
from types import SimpleNamespace

import imageio_ffmpeg
import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from PIL import Image
from test_bag import module_domain, record_run

from swarm_eval.pictures import cli, comparison, drawing, recorded, video
from swarm_eval.scoring.steiner import steiner_tree

pytestmark = pytest.mark.timeout(300)  # the module fixture runs inside the first test

DOMAIN_OFFSET = 53
SNAPSHOT_PIXELS = tuple(round(s * drawing.SNAPSHOT_DPI) for s in drawing.SNAPSHOT_SIZE)
ANIMATION_PIXELS = tuple(round(s * drawing.ANIMATION_DPI) for s in drawing.ANIMATION_SIZE)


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
        timeout=240,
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
        assert pixels_of(image, drawing.LEADER) > 30, f"no leader colour in {path}"
        assert pixels_of(image, drawing.ROBOT) > 30, f"no robots in {path}"


def test_last_frame_shows_the_steiner_tree(rendered):
    _, paths = rendered
    first, last = sorted(p for p in paths if p.suffix == ".png")
    assert pixels_of(rgb(last), drawing.STEINER) > 30
    assert pixels_of(rgb(first), drawing.STEINER) == 0


def test_animation_has_frames(rendered):
    _, paths = rendered
    (gif,) = [p for p in paths if p.suffix == ".gif"]
    image = Image.open(gif)
    assert image.size == ANIMATION_PIXELS
    assert image.n_frames > 1
    image.seek(image.n_frames - 1)
    assert image.info["duration"] == round(1000 * video.HOLD)


def decoded_mp4(path: Path) -> tuple[dict, list[np.ndarray]]:
    """The metadata and the RGB frames (h, w, 3) of a video, decoded by imageio-ffmpeg."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    return meta, [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]


def test_mp4_animation_of_a_bag(rendered, tmp_path):
    """The bundled ffmpeg encodes the run: one video frame per animated tick, plus the hold."""
    bag, _ = rendered
    paths = cli.render_bag(bag, tmp_path, times=[1.0], fps=10, every=50, mp4=True)
    assert paths[-1].suffix == ".mp4"
    ticks = len(recorded.read_run(bag).frames)
    expected = len(drawing.animation_frames(ticks, 50)) + video.hold_frames(10)
    meta, frames = decoded_mp4(paths[-1])
    assert meta["codec"] == "h264" and meta["fps"] == 10
    assert len(frames) == expected
    assert frames[0].shape == (*ANIMATION_PIXELS[::-1], 3)
    assert imageio_ffmpeg.count_frames_and_secs(str(paths[-1]))[0] == expected


def test_mp4_keeps_frame_order_and_holds_the_last(tmp_path):
    """Seven flat grey frames come back in order (within H.264's loss), the last repeated."""
    greys = [30 * k for k in range(7)]
    images = [np.full((120, 160, 3), g, np.uint8) for g in greys]
    path = tmp_path / "greys.mp4"
    video.write_mp4(images, path, fps=5)
    _, frames = decoded_mp4(path)
    hold = video.hold_frames(5)
    assert len(frames) == len(greys) + hold
    means = [float(f.mean()) for f in frames]
    np.testing.assert_allclose(means, greys + [greys[-1]] * hold, atol=3)


def truth(tick: int, ids: list[int], x: list[float]) -> SimpleNamespace:
    """A GroundTruth-like message: robots on the x axis, robot 0 the leader."""
    return SimpleNamespace(
        tick=tick, time=tick / 10, robots=3, ids=ids, x=x, y=[0.0] * len(ids),
        leader_ids=[0], boundary=[False] * len(ids),
    )  # fmt: skip


def test_run_frames_keep_failed_robots_where_they_were_last_seen():
    truths = [truth(0, [0, 1, 2], [0.0, 1.0, 2.0]), truth(1, [0, 1, 2], [0.0, 1.1, 2.2])]
    truths += [truth(2, [0, 1], [0.0, 1.2]), truth(3, [0, 1], [0.0, 1.3])]
    failures = [SimpleNamespace(tick=2, ids=[2])]
    outcome = recorded.Outcome(3, 0.3, True, "all", np.array([[0.0, 0.0], [1.3, 0.0]]))
    frames = recorded._frames(truths, failures, outcome)
    assert [f.tick for f in frames] == [0, 1, 2, 3]
    assert [len(f.failed_positions) for f in frames] == [0, 0, 1, 1]
    np.testing.assert_array_equal(frames[3].failed_positions, [[2.2, 0.0]])
    assert frames[0].leader_mask.tolist() == [True, False, False]
    assert [f.steiner is not None for f in frames] == [False, False, False, True]
    assert frames[3].steiner[1].length == pytest.approx(1.3)
    assert frames[3].note == "disconnected at 0.30 s"


def test_draw_swarm_marks_everything():
    positions = np.array([[0.0, 0.0], [0.5, 0.0], [1.0, 0.2], [0.4, 0.8]])
    leaders = np.array([True, False, True, True])
    terminals = positions[leaders]
    fig = Figure()
    ax = fig.add_subplot()
    drawing.draw_swarm(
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
    png, pdf = comparison.comparison_figure(
        tmp_path / "cmp", robots=30, leaders=2, times=(1.0, 4.0)
    )
    width = round(comparison.PANEL_SIZE * 2 * comparison.COMPARISON_DPI)
    height = round((comparison.PANEL_SIZE * 3 + 0.8) * comparison.COMPARISON_DPI)
    assert Image.open(png).size == (width, height)
    assert pdf.stat().st_size > 0
    assert pixels_of(rgb(png), drawing.LEADER) > 30


def test_cli_needs_a_bag_or_comparison():
    done = subprocess.run(["swarm-render"], capture_output=True, text=True, timeout=30)
    assert done.returncode == 2 and "--comparison" in done.stderr
