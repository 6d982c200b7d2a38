"""MJX-JAX's physics step (`mjx.step`, Euler integrator) as its six consecutive stages, so a
stage can be swapped: the env's step with its own terrain collider (`env.physics.hfield_sphere =
"nearest"`, env/terrain_contact.py) and `bench stages`, which times each.

* `position` -- kinematics, com_pos, camlight, tendon, crb, tendon_armature, factor_m (the mass
  matrix and its factorisation);
* `collision` -- `collision_driver.collision` (every colliding geom pair, here the feet against
  the heightfield's prisms);
* `constraint` -- make_constraint (the Jacobian rows of contacts and joint limits),
  transmission, sensor_pos;
* `velocity` -- fwd_velocity (com_vel, passive, rne), sensor_vel, fwd_actuation,
  fwd_acceleration;
* `solver` -- `solver.solve` (the constraint solver's `opt.iterations` / `ls_iterations`);
* `integrate` -- sensor_acc and `euler`.

Internal MJX functions (mujoco-mjx 3.x, pinned): `tests/test_bench.py` checks that the six
equal `mjx.step`, so an MJX that reorders its step fails there.
"""

from __future__ import annotations

from typing import Callable

Stage = Callable  # (mjx.Model, mjx.Data) -> mjx.Data


def stages(collision: Stage | None = None) -> tuple[tuple[str, Stage], ...]:
    """(name, stage) of each stage of `mjx.step`, in its order (module docstring); `collision`
    replaces MJX's collision stage."""
    from swaqjax._mjx import mjx  # noqa: F401  (first: MJX without its notices about a missing Warp)
    from mujoco.mjx._src import collision_driver, constraint, forward, sensor, smooth, solver

    def position(m, d):
        for f in (smooth.kinematics, smooth.com_pos, smooth.camlight, smooth.tendon, smooth.crb,
                  smooth.tendon_armature, smooth.factor_m):
            d = f(m, d)
        return d

    def constraints(m, d):
        return sensor.sensor_pos(m, smooth.transmission(m, constraint.make_constraint(m, d)))

    def velocity(m, d):
        d = sensor.sensor_vel(m, forward.fwd_velocity(m, d))
        return forward.fwd_acceleration(m, forward.fwd_actuation(m, d))

    def integrate(m, d):
        return forward.euler(m, sensor.sensor_acc(m, d))

    return (("position", position), ("collision", collision or collision_driver.collision),
            ("constraint", constraints), ("velocity", velocity), ("solver", solver.solve),
            ("integrate", integrate))


def staged_step(m, d, collision: Stage | None = None):
    """One physics step through `stages(collision)`: `mjx.step(m, d)` with that collision stage."""
    for _, stage in stages(collision):
        d = stage(m, d)
    return d


def collision_stage(hfield_sphere: str) -> Stage | None:
    """The collision stage for `env.physics.hfield_sphere`: None ("prisms": MJX's own) or
    env/terrain_contact.py's ("nearest")."""
    if hfield_sphere == "prisms":
        return None
    if hfield_sphere == "nearest":
        from swaqjax.env import terrain_contact

        return terrain_contact.collision
    raise ValueError(f"env.physics.hfield_sphere = {hfield_sphere!r}: 'prisms' or 'nearest'")


def step_function(hfield_sphere: str) -> Stage:
    """The env's physics step for `env.physics.hfield_sphere`: `mjx.step` under MJX's collider,
    else `staged_step` with `collision_stage(hfield_sphere)`."""
    from swaqjax._mjx import mjx

    collision = collision_stage(hfield_sphere)
    return mjx.step if collision is None else (lambda m, d: staged_step(m, d, collision))
