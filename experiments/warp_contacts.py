"""MJX-Warp's heightfield contacts checked for plausibility, env-step by env-step.

    python experiments/warp_contacts.py --robot g1 --num-envs 92 --steps 200 [--set ...] [--json F]
    python experiments/warp_contacts.py --robot g1 --num-envs 92 --steps 200 --sphere-feet   # the collider, not the shape?

Runs warp_parity's open-loop rollout (same spawns, domains and actions for the same N, seed and
overrides) under Warp, one control step at a time. After each step every contact of the last
physics substep is read from Warp's own arrays (all worlds in one list, each with its world id)
and checked against the geometry it belongs to, as `mj_step` left it (the contacts and
`geom_xpos` both come from the kinematics before that substep's integration):

* `off_geom`: the contact point lies farther than `--reach` (m) beyond the bounding sphere
  (`geom_rbound`) of the robot geom in contact;
* `too_deep`: its penetration depth exceeds that geom's bounding diameter, which a geom resting on
  or stepping into the terrain cannot reach.

`--sphere-feet` replaces each foot capsule of the robot by two spheres of its radius at the ends of
its segment (`env.physics.sphere_feet`, `swaqjax.robots.collision.sphere_feet`), to ask whether a failure is
the capsule path's or the heightfield collider's (MuJoCo Warp sends both through the same
convex GJK/EPA per heightfield prism). Only the last of a control step's physics substeps is
checked unless `--all-substeps`: then each control step's substeps are run again one at a time from
the same state (`substep_fns`, what `env.step` does) and every substep's contacts are checked;
`warp_blowup.py --substeps K` looks inside one control step of one env.

Either is a collider failure, not physics: native MuJoCo (float64) at the same configuration
gives contacts within a centimetre of the foot (docs/RESULTS.md, fourteenth session). Printed: how
many env-steps and contacts failed, the penetration of the plausible ones (median, 99th percentile,
maximum), the first few failures (step, env, terrain, geom, depth, distance
from the geom), and the first blown-up env-step by warp_parity's criterion, to relate the two.
Exit status 0 unless a run fails.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import jax
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import warp_parity as W  # noqa: E402

from swaqjax.config import TERRAIN_TYPES  # noqa: E402

SHOW = 10  # failed contacts printed


def check(contacts: dict[str, np.ndarray], geom_xpos: np.ndarray, rbound: np.ndarray, reach: float) -> np.ndarray:
    """[K] bool: which of K contacts are implausible.

    `contacts`: world [K], geom [K, 2] (the terrain first or second), pos [K, 3] (world frame, m),
    dist [K] (m, < 0 in penetration); `geom_xpos` [N, ngeom, 3]; `rbound` [ngeom] (m, 0 for the
    heightfield, whose bound is not used). The robot geom of a contact is the one with rbound > 0."""
    g = contacts["geom"]
    robot = np.where(rbound[g[:, 1]] > 0, g[:, 1], g[:, 0])
    centre = geom_xpos[contacts["world"], robot]
    off = np.linalg.norm(contacts["pos"] - centre, axis=-1) > rbound[robot] + reach
    deep = -contacts["dist"] > 2 * rbound[robot]
    return off | deep


def substep_fns(env):
    """(begin, substep), both jitted over the env batch: `begin(state, action)` is what `env.step`
    does before its physics, (data, info, the domain's model, the PD targets); `substep(model,
    data, targets, info)` is one physics substep of it (`LocomotionEnv.pd_substep`)."""
    from swaqjax.env import randomize as dr

    def begin(s, a):
        action, data, info = env.pre_physics(s, a)
        return data, info, dr.apply_domain(env.em.mjx_model, info.domain), env.pd_targets(action)

    sub = lambda m, d, t, i: env.pd_substep(m, d, t, i.domain)[0]  # noqa: E731
    return jax.jit(jax.vmap(begin)), jax.jit(jax.vmap(sub))


def read_contacts(data) -> dict[str, np.ndarray]:
    """The active contacts of every world of batched MJX-Warp `data` (host arrays)."""
    d = jax.device_get(data._impl)
    n = int(np.asarray(d.nacon).reshape(-1)[0])
    return {"world": np.asarray(d.contact__worldid[:n]), "geom": np.asarray(d.contact__geom[:n]),
            "pos": np.asarray(d.contact__pos[:n], np.float64), "dist": np.asarray(d.contact__dist[:n], np.float64)}


def scan(args: argparse.Namespace) -> dict:
    env = W.make_env(args, "warp")
    levels, cols = W.tiles(env, args.num_envs)
    m = env.em.mj_model
    rbound = np.asarray(m.geom_rbound, np.float64).copy()
    rbound[m.geom_type == mujoco.mjtGeom.mjGEOM_HFIELD] = 0.0
    state, actions = W.start(env, args)
    vstep = jax.jit(jax.vmap(env.step))
    all_substeps = bool(getattr(args, "all_substeps", False))
    begin, sub = substep_fns(env) if all_substeps else (None, None)
    failed, total, steps_failed, blown, first, depths = 0, 0, set(), [], [], []
    for t in range(args.steps):
        if all_substeps:  # the control step's substeps again, one at a time, from the same state
            data, info, model, targets = begin(state, actions[t])
            checked = []
            for j in range(env.cfg.physics.substeps):
                data = sub(model, data, targets, info)
                checked.append((j, data))
        state = vstep(state, actions[t])
        for j, data in (checked if all_substeps else [(None, state.data)]):
            c = read_contacts(data)
            xpos = np.asarray(data.geom_xpos, np.float64)
            bad = check(c, xpos, rbound, args.reach)
            total += bad.size
            failed += int(bad.sum())
            depths.append(-c["dist"][~bad])
            for k in np.nonzero(bad)[0]:
                e = int(c["world"][k])
                steps_failed.add((t, e))
                if len(first) < SHOW:
                    g = c["geom"][k]
                    robot = int(g[1] if rbound[g[1]] > 0 else g[0])
                    off = float(np.linalg.norm(c["pos"][k] - xpos[e, robot]))
                    first.append({"step": t, "substep": j, "env": e,
                                  "terrain": TERRAIN_TYPES[int(env.grid.col_types[cols[e]])], "level": int(levels[e]),
                                  "geom": mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, robot),
                                  "depth_m": round(-float(c["dist"][k]), 4), "from_geom_m": round(off, 3)})
        step = {k: np.asarray(v)[None] for k, v in W.step_terms(state.metrics).items()}  # as a [1, N] record
        blown += [(t, int(e)) for e in np.nonzero(W.blown(step)[0])[0]]
    env_steps = args.steps * args.num_envs
    depth = np.maximum(np.concatenate(depths), 0.0) if depths else np.zeros(1)
    return {"robot": args.robot, "num_envs": args.num_envs, "steps": args.steps, "overrides": list(args.set),
            "sphere_feet": bool(getattr(args, "sphere_feet", False)), "all_substeps": all_substeps,
            "reach_m": args.reach, "env_steps": env_steps, "contacts": total, "failed_contacts": failed,
            "failed_env_steps": len(steps_failed), "failed_per_env_step": len(steps_failed) / env_steps,
            "plausible_depth_m": {q: round(float(np.quantile(depth, f)), 4) for q, f in
                                  (("p50", 0.5), ("p99", 0.99), ("max", 1.0))},
            "first_failed": first, "blown_env_steps": len(blown), "first_blown": blown[:SHOW],
            "device": f"{jax.devices()[0].device_kind} ({jax.default_backend()})"}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    W.add_rollout_args(p, steps=200)
    p.add_argument("--reach", type=float, default=0.05, help="m beyond a geom's bounding sphere (default 0.05)")
    p.add_argument("--sphere-feet", action="store_true", help="each foot capsule as two spheres (see above)")
    p.add_argument("--all-substeps", action="store_true",
                   help="check every physics substep, not only a control step's last (about twice as slow)")
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    if not W.warp_ready():
        return 2
    if args.sphere_feet:
        args.set = [*args.set, "env.physics.sphere_feet=true"]
    r = scan(args)
    print(f"[contacts] {r['failed_contacts']} of {r['contacts']} contacts implausible, in {r['failed_env_steps']} of "
          f"{r['env_steps']} env-steps ({r['failed_per_env_step']:.2e} per env-step); blown-up env-steps: "
          f"{r['blown_env_steps']} {r['first_blown']}")
    print(f"  penetration of the plausible ones (m): {r['plausible_depth_m']}")
    for f in r["first_failed"]:
        where = "" if f.get("substep") is None else f" substep {f['substep']}"
        print(f"  step {f['step']:4}{where} env {f['env']:4} {f['terrain']:>12} level {f['level']}: {f['geom']} depth "
              f"{f['depth_m']} m, {f['from_geom_m']} m from the geom")
    W.write_json(args.json, r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
