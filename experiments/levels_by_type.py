"""The curriculum level of each env of a checkpoint, by terrain type (for checkpoints written
before the trainer logged `terrain/level_<type>`):

    python experiments/levels_by_type.py --run runs/g1_swaq_s0 [--checkpoint 770]

Prints, per terrain type, the number of envs on its columns, their mean level and the histogram
of levels 0..num_levels-1. Reads the stored arrays only (no env is built)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def main() -> None:
    import orbax.checkpoint as ocp

    from swaqjax.checkpoint import CHECKPOINT_SUBDIR, Checkpointer
    from swaqjax.eval import load_run
    from swaqjax.settings import TERRAIN_TYPES
    from swaqjax.terrain.generate import column_types

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--run", required=True)
    p.add_argument("--checkpoint", type=int, help="default: the latest")
    args = p.parse_args()
    run = Path(args.run)
    cfg = load_run(run)
    with Checkpointer(run, keep=1) as ck:
        it = args.checkpoint if args.checkpoint is not None else ck.latest_iteration()
        portable = ck.kind(it) == "portable"
    state = ocp.StandardCheckpointer().restore((run / CHECKPOINT_SUBDIR / str(it) / "state").absolute())
    info = state if portable else state["env_state"]["info"]
    level, col = np.asarray(info["level"]), np.asarray(info["col"])
    types = column_types(cfg.env.terrain)[col]
    print(f"{run} checkpoint {it}: {len(level)} envs, mean level {level.mean():.2f}")
    for t, name in enumerate(TERRAIN_TYPES):
        on = types == t
        if on.any():
            hist = np.bincount(level[on], minlength=cfg.env.terrain.num_levels)
            print(f"  {name:<12} {on.sum():>5} envs  mean level {level[on].mean():.2f}  levels 0..: {hist.tolist()}")


if __name__ == "__main__":
    main()
