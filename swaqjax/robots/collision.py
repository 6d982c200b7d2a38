"""Collision geoms the committed MJCF leaves out, added to a `mujoco.MjSpec` on demand.

`set_contact_timeconst` makes geoms' contacts stiffer or softer (the env's feet under
`env.physics.contact_timeconst`, sim2sim's `stiff_contacts` row).

The MJCFs let only the feet collide (`swaqjax.robots.build`); `RobotSpec.leg_capsules` describes
capsules along the thighs and shins / calves that the env adds under `env.physics.leg_collisions`
and sim2sim's robustness table adds in its `leg_collisions` row.

`sphere_feet` turns each foot capsule into two spheres at its ends (the env under
`env.physics.sphere_feet`): MJX's heightfield collider tests a capsule against every prism of a
subgrid its bounding radius spans, a small sphere against few (docs/PERFORMANCE.md, thirtieth
session).
"""

from __future__ import annotations

import dataclasses
from typing import Iterable

import mujoco
import numpy as np

from swaqjax.robots.spec import RobotSpec

LEG_SUFFIX = "_leg"  # a leg capsule is named <body>_leg
SPHERE_SUFFIX = "_b"  # a foot capsule becomes two spheres: its own name (one end) and <name>_b (the other)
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


def sphere_feet(spec: mujoco.MjSpec, robot: RobotSpec) -> RobotSpec:
    """Replace, in `spec`, each capsule of `robot.feet_geoms` by two spheres of its radius at the
    ends of its segment, colliding as it did (contype, conaffinity, condim, friction, solref,
    priority); the first keeps the capsule's name, the second is `<name>_b`. Returns `robot` with
    its `feet_geoms` naming the spheres (per foot: each capsule's two, in order).

    The G1's two sole capsules become its soles' four corners (heel x = -0.045 and toe x = 0.115,
    y = +-0.0275 in the ankle-roll frame, radius 0.01 m: the same sole plane), where its URDF has
    its four 5 mm contact spheres. A foot geom that is not a capsule is refused (the Go1's feet
    are spheres already)."""
    feet = []
    for foot in robot.feet_geoms:
        names = []
        for name in foot:
            g = spec.geom(name)
            if g is None:
                raise ValueError(f"env.physics.sphere_feet: {robot.name}'s foot geom {name!r} is not in its MJCF")
            if g.type != mujoco.mjtGeom.mjGEOM_CAPSULE:
                raise ValueError(f"env.physics.sphere_feet: {robot.name}'s foot geom {name!r} is not a capsule "
                                 "(only capsule feet are split into spheres)")
            radius, half = float(g.size[0]), float(g.size[1])
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, np.asarray(g.quat, np.float64))
            axis, centre = rot.reshape(3, 3)[:, 2], np.asarray(g.pos, np.float64)  # a capsule lies along its z
            g.parent.add_geom(name=name + SPHERE_SUFFIX, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0],
                              pos=list(centre + half * axis), contype=g.contype, conaffinity=g.conaffinity,
                              condim=g.condim, group=g.group, friction=list(g.friction), solref=list(g.solref),
                              priority=g.priority, rgba=list(g.rgba))
            g.type, g.size, g.pos, g.quat = mujoco.mjtGeom.mjGEOM_SPHERE, [radius, 0, 0], list(centre - half * axis), [1, 0, 0, 0]
            names += [name, name + SPHERE_SUFFIX]
        feet.append(tuple(names))
    return dataclasses.replace(robot, feet_geoms=tuple(feet))
