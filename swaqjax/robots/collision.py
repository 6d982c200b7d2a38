"""Collision geoms the committed MJCF leaves out, added to a `mujoco.MjSpec` on demand.

The MJCFs let only the feet collide (`swaqjax.robots.build`); `RobotSpec.leg_capsules` describes
capsules along the thighs and shins / calves that the env adds under `env.physics.leg_collisions`
and sim2sim's robustness table adds in its `leg_collisions` row.
"""

from __future__ import annotations

from typing import Sequence

import mujoco

from swaqjax.robots.spec import RobotSpec

LEG_SUFFIX = "_leg"  # a leg capsule is named <body>_leg
COLLISION_GROUP = 3  # the feet's group (swaqjax.robots.urdf)


def add_leg_capsules(spec: mujoco.MjSpec, robot: RobotSpec, condim: int = 3, priority: int = 0,
                     solref: Sequence[float] | None = None) -> list[str]:
    """`robot.leg_capsules` added to their bodies of `spec` as geoms that collide with the ground
    only, as the feet do (contype 1, conaffinity 0), each named `<body>_leg`; returns the names.
    ValueError naming what is missing if the robot defines none or `spec` lacks one's body."""
    if not robot.leg_capsules:
        raise ValueError(f"robot {robot.name} defines no leg capsules (RobotSpec.leg_capsules)")
    names = []
    for body, fromto, radius in robot.leg_capsules:
        b = spec.body(body)
        if b is None:
            raise ValueError(f"the MJCF lacks body {body!r}, which carries a leg capsule of robot {robot.name}")
        geom = b.add_geom(name=body + LEG_SUFFIX, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=list(fromto),
                          size=[radius, 0, 0], contype=1, conaffinity=0, condim=condim, priority=priority,
                          group=COLLISION_GROUP, rgba=[0.9, 0.5, 0.1, 0.5])
        if solref is not None:
            geom.solref = list(solref)
        names.append(geom.name)
    return names
