"""Collision geoms the committed MJCF leaves out, added to a `mujoco.MjSpec` on demand.

`set_contact_timeconst` makes geoms' contacts stiffer or softer (the env's feet under
`env.physics.contact_timeconst`, sim2sim's `stiff_contacts` row).

The MJCFs let only the feet collide (`swaqjax.robots.build`); `RobotSpec.leg_capsules` describes
capsules along the thighs and shins / calves that the env adds under `env.physics.leg_collisions`
and sim2sim's robustness table adds in its `leg_collisions` row.
"""

from __future__ import annotations

from typing import Iterable

import mujoco

from swaqjax.robots.spec import RobotSpec

LEG_SUFFIX = "_leg"  # a leg capsule is named <body>_leg
COLLISION_GROUP = 3  # the feet's group (swaqjax.robots.urdf)


def set_contact_timeconst(geoms: Iterable[mujoco.MjsGeom], timeconst: float) -> None:
    """Each geom's contacts take `timeconst` [s] (its solref[0], damping ratio kept): the geom gets
    it and priority 1 over the ground's 0, so MuJoCo (and MJX) use its solref and friction alone
    rather than the mix of both geoms' (MuJoCo's solmix rule)."""
    for g in geoms:
        g.solref = [timeconst, g.solref[1]]
        g.priority = max(int(g.priority), 1)


def add_leg_capsules(spec: mujoco.MjSpec, robot: RobotSpec, condim: int = 3,
                     timeconst: float | None = None) -> list[str]:
    """`robot.leg_capsules` added to their bodies of `spec` as geoms that collide with the ground
    only, as the feet do (contype 1, conaffinity 0), each named `<body>_leg`, their contacts at
    `timeconst` (`set_contact_timeconst`; None: MuJoCo's default mix); returns the names.
    ValueError naming what is missing if the robot defines none or `spec` lacks one's body."""
    if not robot.leg_capsules:
        raise ValueError(f"robot {robot.name} defines no leg capsules (RobotSpec.leg_capsules)")
    names = []
    for body, fromto, radius in robot.leg_capsules:
        b = spec.body(body)
        if b is None:
            raise ValueError(f"the MJCF lacks body {body!r}, which carries a leg capsule of robot {robot.name}")
        geom = b.add_geom(name=body + LEG_SUFFIX, type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=list(fromto),
                          size=[radius, 0, 0], contype=1, conaffinity=0, condim=condim,
                          group=COLLISION_GROUP, rgba=[0.9, 0.5, 0.1, 0.5])
        if timeconst is not None:
            set_contact_timeconst([geom], timeconst)
        names.append(geom.name)
    return names
