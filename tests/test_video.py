"""`covlm render-episode`: an MP4 that OpenCV reads back with one frame per step."""

from __future__ import annotations

import cv2
from typer.testing import CliRunner

from covlm_mj.cli.main import app


def test_render_episode_writes_a_readable_video(tmp_path):
    out = tmp_path / "ep.mp4"
    args = ["render-episode", "--town", "unseen", "--seed", "3", "--out", str(out), "--scenario", "cut_in"]
    result = CliRunner().invoke(app, [*args, "--backend", "seg", "--view-width", "128"])
    assert result.exit_code == 0, result.output
    frames = int(result.output.split(":")[1].split("frames")[0])
    cap = cv2.VideoCapture(str(out))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == frames > 10
    ok, frame = cap.read()
    assert ok and frame.shape == (2 * 64 + 190, 3 * 128 + 2 * 64, 3)
    assert frame[:128, :384].std() > 10  # the camera panel is not blank
