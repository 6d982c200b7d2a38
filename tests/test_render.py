"""swaqjax.render: the GL backend choice, the PNG fallback of write_video, failures reported not
raised, and (where OpenGL works) two tiny frames of a robot."""

from __future__ import annotations

import builtins
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from swaqjax import render


def test_choose_gl_backend(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert render.choose_gl_backend(gpu=True) == "osmesa"  # a MUJOCO_GL already set is kept
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setitem(sys.modules, "mujoco", sys.modules.get("mujoco", object()))
    assert render.choose_gl_backend(gpu=True) is None  # mujoco already imported: too late to choose
    monkeypatch.delitem(sys.modules, "mujoco")
    assert render.choose_gl_backend(gpu=True) == "egl" == os.environ["MUJOCO_GL"]  # a GPU host: EGL


def test_png_fallback_without_a_video_writer(tmp_path, monkeypatch):
    real_import = builtins.__import__

    def no_writers(name, *args, **kwargs):
        if name.split(".")[0] in ("imageio", "mediapy"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_writers)
    monkeypatch.setattr(render.shutil, "which", lambda name: None)
    images = [np.full((6, 8, 3), i * 40, np.uint8) for i in range(3)]
    info = render.write_video(images, tmp_path / "clip.mp4", fps=25)
    assert info["writer"] == "png" and "ffmpeg -framerate 25" in info["note"]
    frames = sorted((tmp_path / "clip_frames").glob("frame_*.png"))
    assert len(frames) == 3 and (tmp_path / "clip_frames" / "README.txt").is_file()


def test_render_failure_is_reported(tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("no OpenGL context\nmore detail")

    monkeypatch.setattr(render, "render_frames", broken)
    info = render.render_video(None, np.zeros((2, 19)), 1, tmp_path / "x.mp4", fps=50, distance=1.5)
    assert info["frames"] == 2 and "MUJOCO_GL" in info["error"] and "no OpenGL context" in info["error"]
    assert render.frame_stride(0.02) == 1 and render.frame_stride(0.005) == 4


TWO_FRAMES = """
import json, mujoco, numpy as np
from swaqjax import render
from swaqjax.robots import get_robot
model = mujoco.MjModel.from_xml_path(str(get_robot("go1").mjcf_path))
qpos = np.stack([model.key("home").qpos] * 2)
qpos[1, 7:] += 0.4  # the legs move (the camera tracks the base, so a base shift would not show)
images = render.render_frames(model, qpos, model.body("trunk").id, distance=1.5, size=(64, 48))
print(json.dumps({"shapes": [list(i.shape) for i in images], "dtype": str(images[0].dtype),
                  "std": float(images[0].std()), "moved": bool(not np.array_equal(images[0], images[1]))}))
"""


def test_two_tiny_frames():
    """Two 64 x 48 frames through EGL, in a child process: a GL context that cannot be made may
    abort the process, and one made in the test process would stay there."""
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    proc = subprocess.run([sys.executable, "-c", TWO_FRAMES], capture_output=True, text=True, env=env,
                          cwd=Path(__file__).parents[1], timeout=300)
    if proc.returncode != 0:
        pytest.skip(f"no OpenGL here (MUJOCO_GL={env['MUJOCO_GL']}): {proc.stderr.strip().splitlines()[-1:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["shapes"] == [[48, 64, 3]] * 2 and out["dtype"] == "uint8"
    assert out["std"] > 0 and out["moved"]  # a scene, and it moved


def test_contact_sheet_places_a_frame_every_step_three_a_row():
    images = [np.full((40, 60, 3), i, np.uint8) for i in range(11)]  # frame i is all i
    sheet = render.contact_sheet(images, fps=5, every_s=0.4)  # frames 0, 2, 4, 6, 8, 10
    assert sheet.shape == (2 * 30, 3 * 45, 3) and sheet.dtype == np.uint8
    tiles = [int(sheet[r * 30 + 15, c * 45 + 22, 0]) for r in range(2) for c in range(3)]
    assert tiles == [0, 2, 4, 6, 8, 10]
    short = render.contact_sheet(images[:5], fps=5, every_s=0.4, columns=2, scale=1.0)  # frames 0, 2, 4
    assert short.shape == (80, 120, 3) and short[60, 90].tolist() == [255, 255, 255]  # the empty slot: white
    with pytest.raises(ValueError, match="less than one frame"):
        render.contact_sheet(images, fps=5, every_s=0.05)
    with pytest.raises(ValueError, match="at least one frame"):
        render.contact_sheet([], fps=5, every_s=1.0)
