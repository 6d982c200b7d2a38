"""cuDNN LSTM (swaqjax.networks.cudnn_lstm) against today's scan on a GPU: errors and timings.

    PYTHONPATH=$PWD python experiments/cudnn_check.py --out $OUT/cudnn.json    # GPU: B=1024, T=24, H=256, D=47 237
    JAX_PLATFORMS=cpu PYTHONPATH=$PWD python experiments/cudnn_check.py --cpu-small --out /tmp/cudnn.json  # CPU

Needs only jax and flax (no MuJoCo): on the GPU image no setup.sh is needed. --cpu-small runs
the "reference" kernel at B=8, H=16, D=5 11 (about a minute on 2 cores), to test the script.

1. `semantics`: one bare kernel call (`kernel_call`) with random seq_lengths in 1..T against
   `jax.experimental.rnn.lstm_ref`: outputs within each length, what the kernel writes after a
   length, the final (h, c) (the reference takes them at each sequence's last valid step), and
   the gradients in weights, x, h0, c0. Then the same call with some lengths 0, recorded as it
   comes out (values, or the error message): segmented_lstm never relies on length 0.
2. `cases`: segmented_lstm against the scan (swaqjax.networks.lstm.ScannedLSTM's recurrence) for
   each input width D and reset pattern: none, i.i.d. resets at 5 % per env and step, a stress
   case at 12 % (still fits 4 slots per env on average), 30 % (more segments than slots: the
   lax.cond takes the scan fallback) and every env at one step. Errors (max abs, and relative to
   the largest reference value) of hs, final c and h, and the gradients of a random linear loss
   of (hs, c, h) in params, xs and the initial carry, under jax.default_matmul_precision
   "highest" (no TF32 anywhere: the check of exactness) and "default" (what training uses,
   ppo.matmul_precision: TF32 in XLA's dots and in cuDNN).
3. Timings: forward + backward (jit of value_and_grad), the median of --reps runs after a
   compile and a warm-up run, block_until_ready on the outputs; for the scan and for
   segmented_lstm with max_segments 1 (no reset fits: only the "none" case runs cuDNN, the rest
   is scan + the cond; the floor of cuDNN on B full-length sequences), 2, 3 and 4 (at 5 % resets
   a window holds about 2.15 B segments: 2 falls back, 3 and 4 fit), and `bare_kernel`: one
   kernel call on the B windows as full-length sequences, resets ignored (no layout, no cond:
   the floor; its errors are recorded for the "none" case only, where it is exact).

Writes the JSON to --out and prints a table. Exit 0 unless something fails to run.
"""

from __future__ import annotations

import argparse
import inspect
import json
import statistics
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import rnn

from swaqjax.networks.cudnn_lstm import (
    check_kernel,
    kernel_call,
    pack_weights,
    scan_lstm,
    segment_layout,
    segmented_lstm,
)
from swaqjax.networks.lstm import torch_uniform

RESET_CASES = {"none": 0.0, "p05": 0.05, "stress_p12": 0.12, "overflow_p30": 0.30, "all_at_t12": None}
PRECISIONS = ("highest", "default")


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="JSON file to write")
    ap.add_argument("--cpu-small", action="store_true", help="kernel 'reference', B=8, T=24, D=5 11, H=16, 2 reps")
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=24)
    ap.add_argument("--dims", type=int, nargs="+", default=[47, 237])
    ap.add_argument("--hidden", type=int, default=256)
    ap.add_argument("--max-segments", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    args.kernel = "cudnn"
    if args.cpu_small:
        args.kernel, args.batch, args.dims, args.hidden, args.reps = "reference", 8, [5, 11], 16, 2
    return args


def max_err(got, want) -> dict[str, float]:
    """Max abs error over all leaves, and relative to the largest |reference| value."""
    g = np.concatenate([np.ravel(np.asarray(x, np.float64)) for x in jax.tree.leaves(got)])
    w = np.concatenate([np.ravel(np.asarray(x, np.float64)) for x in jax.tree.leaves(want)])
    err = float(np.max(np.abs(g - w)))
    return {"abs": err, "rel": err / max(float(np.max(np.abs(w))), 1e-30)}


def timed(fn, *args, reps: int) -> dict[str, float]:
    """Compile + first run seconds, then the median (and min) ms of `reps` runs after a warm-up."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(fn(*args))
    runs = []
    for _ in range(reps):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        runs.append(1e3 * (time.perf_counter() - t0))
    return {"compile_s": compile_s, "median_ms": statistics.median(runs), "min_ms": min(runs)}


def semantics(kernel: str, B: int, T: int, D: int, H: int, key) -> dict:
    """A bare kernel call with ragged seq_lengths against lstm_ref, forward and gradients."""
    k = jax.random.split(key, 8)
    lengths = jax.random.randint(k[0], (B,), 1, T + 1, dtype=jnp.int32).at[0].set(T).at[1].set(1)
    x = jax.random.normal(k[1], (B, T, D))
    h0, c0 = jax.random.normal(k[2], (1, B, H)), jax.random.normal(k[3], (1, B, H))
    w = rnn.init_lstm_weight(k[4], D, H, 1, False)
    wy, wh, wc = jax.random.normal(k[5], (B, T, H)), jax.random.normal(k[6], (1, B, H)), jax.random.normal(k[7], (1, B, H))
    mask = (jnp.arange(T)[None] < lengths[:, None])[..., None]

    def ref_call(x, h0, c0, w, lengths):
        return rnn.lstm_ref(x, h0, c0, *rnn.unpack_lstm_weights(w, D, H, 1, False), lengths, D, H, 1, 0.0, False)

    def loss(call, w, x, h0, c0, lengths):
        y, h_n, c_n = call(x, h0, c0, w, lengths)
        return jnp.sum(jnp.where(mask, y, 0) * wy) + jnp.sum(h_n * wh) + jnp.sum(c_n * wc), (y, h_n, c_n)

    def both(call):
        f = jax.jit(jax.value_and_grad(lambda *a: loss(call, *a), argnums=(0, 1, 2, 3), has_aux=True))
        (_, out), grads = f(w, x, h0, c0, lengths)
        return out, grads

    out = {}
    with jax.default_matmul_precision("highest"):
        (y, h_n, c_n), g = both(lambda *a: kernel_call(kernel, *a))
        (y_r, h_r, c_r), g_r = both(ref_call)
    m = np.asarray(mask[..., 0])
    out["y_within_lengths"] = max_err(np.asarray(y)[m], np.asarray(y_r)[m])
    out["y_after_lengths_max_abs"] = float(np.max(np.abs(np.asarray(y)[~m]), initial=0.0))
    out["h_n"], out["c_n"] = max_err(h_n, h_r), max_err(c_n, c_r)
    out["grad_w"], out["grad_x"] = max_err(g[0], g_r[0]), max_err(g[1], g_r[1])
    out["grad_h0"], out["grad_c0"] = max_err(g[2], g_r[2]), max_err(g[3], g_r[3])
    out["grad_x_after_lengths_max_abs"] = float(np.max(np.abs(np.asarray(g[1])[~m]), initial=0.0))
    # length 0 for a few sequences: what comes out (segmented_lstm never passes 0)
    zl = lengths.at[2:4].set(0)
    try:
        with jax.default_matmul_precision("highest"):
            y0, h0_out, c0_out = jax.jit(lambda *a: kernel_call(kernel, *a))(x, h0, c0, w, zl)
            y0, h0_out = np.asarray(y0), np.asarray(h0_out)
        keep = np.asarray(zl) > 0
        out["zero_length"] = {
            "ran": True,
            "others_y_within_lengths": max_err(y0[keep][m[keep]], np.asarray(y_r)[keep][m[keep]]),
            "zero_len_y_max_abs": float(np.max(np.abs(y0[~keep]))),
            "zero_len_h_n_minus_h0_max_abs": float(np.max(np.abs(h0_out[0, ~keep] - np.asarray(h0)[0, ~keep]))),
            "zero_len_h_n_max_abs": float(np.max(np.abs(h0_out[0, ~keep]))),
        }
    except Exception as e:  # noqa: BLE001 (recorded: which error cuDNN gives is the finding)
        out["zero_length"] = {"ran": False, "error": f"{type(e).__name__}: {str(e)[:500]}"}
    return out


def make_resets(case: str, T: int, B: int, key) -> np.ndarray:
    p = RESET_CASES[case]
    if p is None:
        r = np.zeros((T, B), bool)
        r[T // 2] = True
        return r
    return np.asarray(jax.random.bernoulli(key, p, (T, B)))


def loss_fn(forward):
    def loss(params, xs, carry, resets, w_hs, w_c, w_h):
        (c, h), hs = forward(params, carry, xs, resets)
        return jnp.sum(hs * w_hs) + jnp.sum(c * w_c) + jnp.sum(h * w_h), ((c, h), hs)
    return jax.jit(jax.value_and_grad(loss, argnums=(0, 1, 2), has_aux=True))


def run_cases(args, D: int, key) -> tuple[list[dict], dict]:
    T, B, H = args.steps, args.batch, args.hidden
    k = jax.random.split(key, 10)
    init = torch_uniform(H)
    params = {"w_ih": init(k[0], (D, 4 * H)), "w_hh": init(k[1], (H, 4 * H)),
              "b_ih": init(k[2], (4 * H,)), "b_hh": init(k[3], (4 * H,))}
    xs = jax.random.normal(k[4], (T, B, D))
    carry = (0.5 * jax.random.normal(k[5], (B, H)), 0.5 * jax.random.normal(k[6], (B, H)))
    weights = (jax.random.normal(k[7], (T, B, H)) / np.sqrt(T * B),
               jax.random.normal(k[8], (B, H)) / np.sqrt(B), jax.random.normal(k[9], (B, H)) / np.sqrt(B))
    def bare_kernel(p, cr, x, r):  # timing floor: B full-length sequences, resets ignored, no layout, no cond
        c0, h0 = cr
        y, h_n, c_n = kernel_call(args.kernel, x.transpose(1, 0, 2), h0[None], c0[None], pack_weights(p),
                                  jnp.full((B,), T, jnp.int32))
        return (c_n[0], h_n[0]), y.transpose(1, 0, 2)

    variants = {"scan": scan_lstm, "bare_kernel": bare_kernel}
    for s in args.max_segments:
        variants[f"segmented_s{s}"] = lambda p, cr, x, r, s=s: segmented_lstm(p, cr, x, r, max_segments=s,
                                                                              kernel=args.kernel)
    programs = {prec: {name: loss_fn(f) for name, f in variants.items()} for prec in PRECISIONS}
    s_main = max(args.max_segments)
    rows, compile_s = [], {}
    for i, case in enumerate(RESET_CASES):
        resets = make_resets(case, T, B, jax.random.fold_in(key, 100 + i))
        count = int(segment_layout(jnp.asarray(resets), B * T).count)
        row = {"D": D, "case": case, "reset_rate": float(resets[1:].mean()), "segments": count,
               "fits": {str(s): count <= B * min(s, T) for s in args.max_segments}, "errors": {}, "timings": {}}
        for prec in PRECISIONS:
            with jax.default_matmul_precision(prec):
                outs, row["timings"][prec] = {}, {}
                for name, f in programs[prec].items():
                    a = (params, xs, carry, resets, *weights)
                    t = timed(f, *a, reps=args.reps)
                    compile_s.setdefault(f"D{D}/{prec}/{name}", t["compile_s"])
                    row["timings"][prec][name] = {"median_ms": t["median_ms"], "min_ms": t["min_ms"]}
                    (_, ((c, h), hs)), grads = f(*a)
                    outs[name] = {"hs": hs, "c": c, "h": h, "grad_params": grads[0], "grad_xs": grads[1],
                                  "grad_carry": grads[2]}
            ref = outs["scan"]
            row["errors"][prec] = {name: {q: max_err(o[q], ref[q]) for q in ref} for name, o in outs.items()
                                   if name != "scan" and (name != "bare_kernel" or case == "none")}
        rows.append(row)
        e = row["errors"]["highest"][f"segmented_s{s_main}"]
        tm = row["timings"]["default"]
        print(f"D={D:4d} {case:13s} segments={count:6d} fits(s{s_main})={row['fits'][str(s_main)]!s:5s} "
              f"highest err hs={e['hs']['abs']:.1e} c={e['c']['abs']:.1e} grad_params(rel)={e['grad_params']['rel']:.1e} "
              f"| default fwd+bwd ms: " + " ".join(f"{n}={v['median_ms']:.2f}" for n, v in tm.items()), flush=True)
    return rows, compile_s


def meta(args) -> dict:
    d = jax.devices()[0]
    info = {"jax": jax.__version__, "backend": jax.default_backend(), "device": d.device_kind,
            "kernel": args.kernel, "batch": args.batch, "steps": args.steps, "dims": args.dims,
            "hidden": args.hidden, "max_segments": args.max_segments, "reps": args.reps,
            "lstm_signature": str(inspect.signature(rnn.lstm)),
            "lstm_has_precision_arg": "precision" in inspect.signature(rnn.lstm).parameters}
    try:
        import jaxlib
        info["jaxlib"] = jaxlib.__version__
        from jax._src.lib import cuda_versions  # private; present on CUDA builds
        if cuda_versions is not None:
            info["cudnn"] = cuda_versions.cudnn_get_version()
    except Exception as e:  # noqa: BLE001 (informational only)
        info["cudnn"] = f"unknown ({type(e).__name__})"
    return info


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        check_kernel(args.kernel)
    except ValueError as e:
        print(f"error: {e} (off a GPU pass --cpu-small)", file=sys.stderr)
        return 2
    key = jax.random.key(args.seed)
    report = {"meta": meta(args)}
    print(json.dumps(report["meta"]), flush=True)
    t0 = time.perf_counter()
    report["semantics"] = {
        str(D): semantics(args.kernel, min(args.batch, 64), args.steps, D, args.hidden, jax.random.fold_in(key, D))
        for D in args.dims}
    for D, s in report["semantics"].items():
        print(f"semantics D={D}: " + json.dumps(s), flush=True)
    report["cases"], report["compile_s"] = [], {}
    for D in args.dims:
        rows, comp = run_cases(args, D, jax.random.fold_in(key, 1000 + D))
        report["cases"] += rows
        report["compile_s"].update(comp)
    report["total_s"] = time.perf_counter() - t0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1))
    print(f"wrote {args.out} ({report['total_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
