"""Offscreen rendering of MuJoCo states: OpenGL set-up, a camera tracking the base, frames, mp4/PNG.

Used by `swaqjax.eval --video` (states of the MJX env) and `swaqjax.sim2sim --video` (states of
plain MuJoCo); neither depends on the other, and nothing here needs JAX.

    choose_gl_backend()                                   # before `mujoco` is first imported
    images = render_frames(model, qpos [F, nq], base_body, distance=1.5)   # [H, W, 3] uint8 each
    info = write_video(images, "out.mp4", fps=50)         # mp4, or PNG frames + a note
    info = render_video(model, qpos, base_body, "out.mp4", fps=50, distance=1.5)   # both, never raises
    sheet = contact_sheet(images, fps=50, every_s=2.0)    # frames at 0, 2, 4, ... s, three a row

MuJoCo reads MUJOCO_GL when it is first imported, so `choose_gl_backend` must run before that;
this module imports `mujoco` only inside its functions. On a headless Linux box EGL is the only
backend that can work (GLFW needs a window); without a GPU it runs through Mesa's software EGL,
slowly (~1-2 s per 640 x 480 frame of a large heightfield scene).
"""

from __future__ import annotations

import copy
import ctypes.util
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

VIDEO_SIZE = (640, 480)  # width, height [px]
VIDEO_FPS = 50
SHEET_COLUMNS = 3  # frames a row of a contact sheet
SHEET_SCALE = 0.75  # each frame's size on it (640 x 480 -> 480 x 360)
TERRAIN_RGBA = (0.62, 0.66, 0.72, 1.0)


def headless() -> bool:
    """True on a Linux box without an X or Wayland display."""
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def choose_gl_backend(gpu: bool = False) -> str | None:
    """Pick MuJoCo's OpenGL backend before `mujoco` is first imported (it reads MUJOCO_GL then).

    EGL when `gpu` (the caller knows: eval asks JAX) or on a headless Linux box with libEGL;
    otherwise MuJoCo's default (GLFW, which needs a display). A MUJOCO_GL already set, or
    mujoco already imported, is left alone. Returns the MUJOCO_GL in force (None: unset).
    """
    if "MUJOCO_GL" not in os.environ and "mujoco" not in sys.modules:
        if gpu or (headless() and ctypes.util.find_library("EGL")):
            os.environ["MUJOCO_GL"] = "egl"
    return os.environ.get("MUJOCO_GL")


def tracking_camera(base_body: int, distance: float, qpos0: np.ndarray | None = None,
                    azimuth_offset: float = 45.0, elevation: float = -20.0) -> Any:
    """A `mujoco.MjvCamera` tracking body `base_body` from `distance` m, `elevation` deg.

    With `qpos0` (a free-base qpos: quaternion w, x, y, z at [3:7]) the view is from behind-left
    of the initial heading (`azimuth_offset` deg from it); else from azimuth `azimuth_offset`.
    """
    import mujoco

    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    cam.trackbodyid = int(base_body)
    cam.distance = float(distance)
    cam.elevation = float(elevation)
    heading = 0.0
    if qpos0 is not None:
        w, z = float(qpos0[3]), float(qpos0[6])
        heading = math.degrees(2 * math.atan2(z, w))
    cam.azimuth = heading + azimuth_offset
    return cam


def _visual_copy(model: Any, size: tuple[int, int]) -> Any:
    """A copy of `model` with brighter lights, a light-grey terrain and an offscreen buffer of
    at least `size`; the caller's model is left as it was built."""
    import mujoco

    m = copy.deepcopy(model)
    width, height = size
    m.vis.headlight.ambient[:] = 0.35
    m.vis.headlight.diffuse[:] = 0.7
    m.vis.headlight.specular[:] = 0.1
    terrain = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "terrain")
    if terrain >= 0:
        m.geom_rgba[terrain] = TERRAIN_RGBA
    m.vis.global_.offwidth = max(m.vis.global_.offwidth, width)
    m.vis.global_.offheight = max(m.vis.global_.offheight, height)
    return m


def render_frames(model: Any, qpos: np.ndarray, base_body: int, distance: float,
                  size: tuple[int, int] = VIDEO_SIZE, log: Callable[[str], Any] = lambda s: None,
                  progress_every_s: float = 20.0) -> list[np.ndarray]:
    """[H, W, 3] uint8 images of the states `qpos` [F, nq] of `model` (a `mujoco.MjModel`), seen
    by a camera tracking `base_body` from `distance` m (behind-left of the first frame's heading).

    Logs a progress line (frames done, s per frame, ETA) at most every `progress_every_s` s of
    wall time, and one when the first frame is done (software GL can take seconds per frame)."""
    import mujoco

    qpos = np.asarray(qpos)
    m = _visual_copy(model, size)
    data = mujoco.MjData(m)
    cam = tracking_camera(base_body, distance, qpos[0] if len(qpos) else None)
    t0 = time.perf_counter()
    renderer = mujoco.Renderer(m, height=size[1], width=size[0])
    try:
        images = []
        last_log = None
        for q in qpos:
            data.qpos[:] = q
            mujoco.mj_forward(m, data)
            renderer.update_scene(data, camera=cam)
            images.append(renderer.render().copy())
            now = time.perf_counter()
            if last_log is None or now - last_log >= progress_every_s:
                last_log = now
                per = (now - t0) / len(images)
                log(f"rendering: frame {len(images)}/{len(qpos)}, {now - t0:.1f} s so far ({per:.2f} s/frame), "
                    f"ETA {per * (len(qpos) - len(images)):.0f} s")
    finally:
        renderer.close()
    return images


def write_video(images: Sequence[np.ndarray], path: Path | str, fps: float) -> dict:
    """Write an mp4 with imageio or mediapy or an ffmpeg binary; else PNG frames + a note.

    Returns {"path", "writer": "imageio" | "mediapy" | "ffmpeg" | "png"} (+ "note" for PNG).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    images = list(images)
    try:
        import imageio.v2 as imageio

        imageio.mimwrite(path, images, fps=fps)
        return {"path": str(path), "writer": "imageio"}
    except Exception:  # not installed, or no ffmpeg plugin
        pass
    try:
        import mediapy

        mediapy.write_video(path, images, fps=fps)
        return {"path": str(path), "writer": "mediapy"}
    except Exception:
        pass
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg and images:
        h, w = images[0].shape[:2]
        cmd = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}",
               "-r", f"{fps:g}", "-i", "-", "-pix_fmt", "yuv420p", "-vcodec", "libx264", str(path)]
        proc = subprocess.run(cmd, input=b"".join(np.ascontiguousarray(i).tobytes() for i in images),
                              capture_output=True)
        if proc.returncode == 0:
            return {"path": str(path), "writer": "ffmpeg"}
    frames_dir = path.with_name(path.stem + "_frames")
    frames_dir.mkdir(parents=True, exist_ok=True)
    write_pngs(images, frames_dir)
    note = (f"no video writer (imageio[ffmpeg], mediapy or ffmpeg) is installed: wrote {len(images)} PNG frames to "
            f"{frames_dir}; make the mp4 with: ffmpeg -framerate {fps:g} -i {frames_dir}/frame_%05d.png "
            f"-pix_fmt yuv420p {path}")
    (frames_dir / "README.txt").write_text(note + "\n")
    return {"path": str(frames_dir), "writer": "png", "note": note}


def write_pngs(images: Sequence[np.ndarray], directory: Path | str, names: Sequence[str] | None = None) -> list[Path]:
    """`directory`/frame_00000.png, ... (or `names`) (Pillow, else matplotlib); returns the paths."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    names = names if names is not None else [f"frame_{i:05d}.png" for i in range(len(images))]
    paths = [directory / n for n in names]
    try:
        from PIL import Image

        for p, img in zip(paths, images):
            Image.fromarray(img).save(p)
    except ImportError:
        from matplotlib.image import imsave

        for p, img in zip(paths, images):
            imsave(p, img)
    return paths


def contact_sheet(images: Sequence[np.ndarray], fps: float, every_s: float, columns: int = SHEET_COLUMNS,
                  scale: float = SHEET_SCALE) -> np.ndarray:
    """One image of the frames at 0, `every_s`, 2 `every_s`, ... s (of `images` [H, W, 3] uint8
    taken at `fps`), each scaled by `scale`, `columns` a row from the top left, white where a row
    is short: [rows * h, columns * w, 3] uint8. ValueError for no images or a step under a frame."""
    if not images:
        raise ValueError("a contact sheet needs at least one frame")
    step = int(round(every_s * fps))
    if step < 1:
        raise ValueError(f"a frame every {every_s} s at {fps:g} fps is less than one frame apart")
    from PIL import Image

    h0, w0 = images[0].shape[:2]
    w, h = max(int(round(w0 * scale)), 1), max(int(round(h0 * scale)), 1)
    picks = [Image.fromarray(np.ascontiguousarray(images[i])).resize((w, h), Image.LANCZOS)
             for i in range(0, len(images), step)]
    rows = -(-len(picks) // columns)
    sheet = np.full((rows * h, columns * w, 3), 255, np.uint8)
    for k, tile in enumerate(picks):
        r, c = divmod(k, columns)
        sheet[r * h:(r + 1) * h, c * w:(c + 1) * w] = np.asarray(tile.convert("RGB"))
    return sheet


def frame_stride(dt: float, fps: float = VIDEO_FPS) -> int:
    """Every how many states of time step `dt` [s] a frame is taken for `fps` frames per second."""
    return max(int(round(1.0 / fps / dt)), 1)


def render_video(model: Any, qpos: np.ndarray, base_body: int, path: Path | str | None, fps: float, distance: float,
                 size: tuple[int, int] = VIDEO_SIZE, log: Callable[[str], Any] = lambda s: None,
                 sheet: Path | str | None = None, sheet_every_s: float = 2.0) -> dict:
    """Render `qpos` [F, nq] and write it to `path` (None: no video) and, with `sheet`, a PNG
    contact sheet of a frame every `sheet_every_s` s there; never raises: a failure is returned as
    {"frames", "fps", "error"} with what to do (set MUJOCO_GL), the numbers of the caller's
    evaluation being unaffected. Success: {"frames", "fps"[, "path", "writer", "note"][, "sheet"]}."""
    info: dict[str, Any] = {"fps": float(fps), "frames": int(np.shape(qpos)[0])}
    try:
        images = render_frames(model, qpos, base_body, distance, size, log)
    except Exception as e:  # no OpenGL (headless CPU box), bad driver, ...
        gl = os.environ.get("MUJOCO_GL", "(unset: GLFW)")
        first = str(e).strip().splitlines()[0] if str(e).strip() else ""
        msg = (f"rendering failed with MUJOCO_GL={gl}: {type(e).__name__}: {first}"
               f" -- on a headless machine set MUJOCO_GL=egl (GPU or Mesa) or MUJOCO_GL=osmesa (needs libOSMesa) "
               f"before running; the evaluation numbers are unaffected")
        log(f"warning: {msg}")
        return {**info, "error": msg}
    target = path
    try:
        if path is not None:
            info.update(write_video(images, path, fps))
            log(f"video: {info.get('path')} ({info['frames']} frames){' -- ' + info['note'] if 'note' in info else ''}")
        if sheet is not None:
            target = sheet
            write_pngs([contact_sheet(images, fps, sheet_every_s)], Path(sheet).parent, [Path(sheet).name])
            info["sheet"] = str(sheet)
            log(f"frames: {sheet} (a frame every {sheet_every_s:g} s, {SHEET_COLUMNS} a row)")
    except Exception as e:
        msg = f"writing {target} failed: {type(e).__name__}: {e}"
        log(f"warning: {msg}")
        return {**info, "error": msg}
    return info
