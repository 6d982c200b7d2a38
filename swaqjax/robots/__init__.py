"""The robots: `ROBOTS` maps a name to its `RobotSpec`; the MJCF lives in `assets/`.

    spec = get_robot("go1")
    model = load_model(spec)          # mujoco.MjModel of the committed MJCF
    mjspec = load_spec(spec)          # mujoco.MjSpec, to add terrain before compiling

Only `swaqjax.robots.build` (asset regeneration) needs example-robot-data; nothing here does.
"""

from __future__ import annotations

import mujoco

from swaqjax.robots.g1 import G1
from swaqjax.robots.go1 import GO1
from swaqjax.robots.spec import ASSETS_DIR, RobotSpec

ROBOTS: dict[str, RobotSpec] = {"go1": GO1, "g1": G1}

__all__ = ["ASSETS_DIR", "G1", "GO1", "ROBOTS", "RobotSpec", "get_robot", "load_model", "load_spec"]


def get_robot(name: str) -> RobotSpec:
    """The `RobotSpec` called `name`; ValueError listing the known robots otherwise."""
    try:
        return ROBOTS[name]
    except KeyError:
        raise ValueError(f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}") from None


def load_spec(spec: RobotSpec) -> mujoco.MjSpec:
    """The robot's MJCF as an (uncompiled) `mujoco.MjSpec`: the env adds its terrain to it."""
    return mujoco.MjSpec.from_file(str(spec.mjcf_path))


def load_model(spec: RobotSpec) -> mujoco.MjModel:
    """The robot's MJCF compiled as is (no terrain)."""
    return mujoco.MjModel.from_xml_path(str(spec.mjcf_path))
