"""One env of warp_parity.py's rollout, traced step by step: where a blow-up starts.

    python experiments/warp_parity.py --robot g1 --num-envs 92 --steps 200     # names the env and step
    python experiments/warp_blowup.py --robot g1 --num-envs 92 --env 37 --steps 140 [--impls warp jax]
        [--set env.physics.solver_iterations=10 ...]
    python experiments/warp_blowup.py --robot g1 --num-envs 92 --env 37 --steps 140 --branch 130 \
        --variants "" "env.physics.solver_iterations=10 env.physics.ls_iterations=20"
    python experiments/warp_blowup.py --robot g1 --num-envs 92 --env 0 --steps 40 --substeps 31 \
        --set env.physics.solver_iterations=10 env.physics.ls_iterations=20

The rollout is warp_parity's (same spawns, domains and open-loop actions for the same N and seed),
so the env that blew up there blows up here. Printed per impl, for the 15 control steps before
`--steps`: the largest |qvel| of the env (rad/s or m/s), its weighted joint-acceleration penalty,
whether it terminated, the base height (world z, m); then the first blown-up step (by
warp_parity's criterion, `blown`) with the velocities that led into it.

`--branch K --variants V...` asks whether a setting removes the blow-up without changing the path
that led to it: Warp runs the rollout to step K under the run's settings, then continues from that
same state once per variant (each a space-separated list of extra `--set` overrides; "" = none)
and prints, per variant, the first blown-up step of env `--env` and of any env after K, and the
largest |qvel| of `--env` after K. A variant's model may differ only in options and parameters
(solver iterations, time step), not in shapes, since the state is carried over.

`--substeps K` looks inside control step K: Warp runs the rollout to K, then K's physics substeps
one at a time (`LocomotionEnv.pd_substep`); before each it prints every contact Warp makes for
env `--env` (geoms, depth, point, normal, the summed constraint force of its rows) beside the
deepest contact native MuJoCo (float64, `mj_forward` on the same compiled scene) makes at the
same configuration. A collider failure shows as a Warp contact metres deep, off the foot, where
native MuJoCo's stay within a centimetre.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import jax
import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import warp_contacts as WC  # noqa: E402
import warp_parity as W  # noqa: E402



def trace(args: argparse.Namespace, impl: str) -> dict[str, np.ndarray]:
    """{qvel [T, nv], pre_qvel [T, nv], z [T], terminated [T], reward/* [T]} of env `args.env`."""
    env = W.make_env(args, impl)
    levels, cols = W.tiles(env, args.num_envs)
    state, actions = W.start(env, args)
    e = args.env

    def record(s, nxt):
        return {"qvel": nxt.data.qvel[e], "pre_qvel": s.data.qvel[e], "z": nxt.data.qpos[e, 2],
                "terminated": nxt.terminated[e], **{k: v[e] for k, v in W.step_terms(nxt.metrics).items()}}

    _, rec = W.stepper(env, record)(state, actions)
    print(f"[blowup] {impl}: env {e} on level {levels[e]}, column {cols[e]}", flush=True)
    return {k: np.asarray(v) for k, v in rec.items()}


def branch(args: argparse.Namespace) -> list[dict]:
    """Per variant: {variant, first_blown_env_step (of `--env`, or None), first_blown_any, max_qvel}."""
    base = W.make_env(args, "warp")
    state, actions = W.start(base, args)
    k, e = args.branch, args.env

    def run(env, s, acts):
        return W.stepper(env, lambda _, n: {**W.step_terms(n.metrics), "qvel": jax.numpy.abs(n.data.qvel[e]).max()})(s, acts)

    mid, _ = run(base, state, actions[:k])
    out = []
    for v in args.variants:
        extra = argparse.Namespace(**{**vars(args), "set": [*args.set, *v.split()]})
        _, rec = run(W.make_env(extra, "warp"), mid, actions[k:])
        bad = W.blown(rec)  # [T - k, N]
        env_t = np.nonzero(bad[:, e])[0]
        any_t = np.nonzero(bad.any(1))[0]
        r = {"variant": v or "(the run's settings)", "first_blown_env_step": int(env_t[0]) + k if env_t.size else None,
             "first_blown_any": int(any_t[0]) + k if any_t.size else None,
             "blown_env_steps": int(bad.sum()), "max_qvel": float(np.asarray(rec["qvel"]).max())}
        print(f"[blowup] from step {k}, {r['variant']}: env {e} blows up at {r['first_blown_env_step']}, "
              f"any env at {r['first_blown_any']} ({r['blown_env_steps']} env-steps), "
              f"max|qvel| of env {e} {r['max_qvel']:.3g}", flush=True)
        out.append(r)
    return out


def substeps(args: argparse.Namespace) -> list[dict]:
    """Per substep of control step `args.substeps`: {substep, max_qvel (of `--env`, before it),
    warp: [contacts], native_deepest_m}; each contact {geoms, depth_m, pos, normal, force_n}."""
    env = W.make_env(args, "warp")
    state, actions = W.start(env, args)
    k, e = args.substeps, args.env
    mid, _ = W.stepper(env, lambda *_: {})(state, actions[:k])

    begin, sub = WC.substep_fns(env)
    data, info, model, targets = begin(mid, actions[k])
    m = env.em.mj_model
    native = mujoco.MjData(m)
    name = lambda g: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g))  # noqa: E731
    out = []
    for j in range(env.cfg.physics.substeps):
        qpos = np.asarray(data.qpos[e], np.float64)
        native.qpos[:] = qpos
        native.qvel[:] = 0.0
        mujoco.mj_forward(m, native)
        deepest = max((-c.dist for c in native.contact[:native.ncon]), default=0.0)
        row = {"substep": j, "max_qvel": float(np.abs(np.asarray(data.qvel[e])).max()), "native_deepest_m": deepest,
               "native_contacts": int(native.ncon)}
        data = sub(model, data, targets, info)  # its contacts are those this substep solved with
        c = WC.read_contacts(data)
        impl = jax.device_get(data._impl)
        row["warp"] = []
        for i in np.nonzero(c["world"] == e)[0]:
            addr = np.asarray(impl.contact__efc_address[i])
            rows = addr[addr >= 0]
            force = float(np.asarray(impl.efc__force)[e, rows].sum()) if rows.size else 0.0
            row["warp"].append({"geoms": f"{name(c['geom'][i, 0])}-{name(c['geom'][i, 1])}",
                                "depth_m": -float(c["dist"][i]), "pos": np.round(c["pos"][i], 3).tolist(),
                                "normal": np.round(np.asarray(impl.contact__frame[i][0], np.float64), 3).tolist(),
                                "force_n": force})
        print(f"[blowup] step {k} substep {j}: max|qvel| before {row['max_qvel']:.3g}; native MuJoCo: "
              f"{row['native_contacts']} contacts, deepest {deepest:.4f} m; Warp:", flush=True)
        for w in row["warp"]:
            print(f"    {w['geoms']:<28} depth {w['depth_m']:8.4f} m at {w['pos']} normal {w['normal']} "
                  f"force {w['force_n']:.3g} N")
        out.append(row)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    W.add_rollout_args(p, steps=200)
    p.add_argument("--env", type=int, required=True)
    p.add_argument("--impls", nargs="+", default=["warp", "jax"], choices=["warp", "jax"])
    p.add_argument("--branch", type=int, help="continue Warp's rollout from this step under each --variants")
    p.add_argument("--variants", nargs="+", default=[""], metavar="SETS",
                   help='with --branch: space-separated --set overrides per variant ("" = none)')
    p.add_argument("--substeps", type=int, metavar="K", help="Warp's and native MuJoCo's contacts in control step K")
    args = p.parse_args(argv)
    for flag in ("branch", "substeps"):
        if getattr(args, flag) is not None and not 0 < getattr(args, flag) < args.steps:
            p.error(f"--{flag} {getattr(args, flag)}: must be in (0, --steps {args.steps})")
    if ("warp" in args.impls or args.branch is not None or args.substeps is not None) and not W.warp_ready():
        return 2
    if args.branch is not None:
        branch(args)
        return 0
    if args.substeps is not None:
        substeps(args)
        return 0
    for impl in args.impls:
        r = trace(args, impl)
        for t in range(max(0, args.steps - 15), args.steps):
            print(f"{impl:5} step {t:4}  max|qvel| {np.abs(r['qvel'][t]).max():9.3g}  joint_acc {r['reward/joint_acc'][t]:10.3g}"
                  f"  terminated {int(r['terminated'][t])}  failed {int(r['failed'][t])}  z {r['z'][t]:6.3f}")
        bad = np.nonzero(W.blown({k: v[:, None] for k, v in r.items()})[:, 0])[0]
        if bad.size:
            t = int(bad[0])
            print(f"{impl}: first blown-up step {t}; qvel entering it: {np.round(r['pre_qvel'][t].astype(float), 1).tolist()}")
        else:
            print(f"{impl}: no blown-up step in {args.steps}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
