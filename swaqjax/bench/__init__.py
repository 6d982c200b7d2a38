"""Throughput benchmark (package): `python -m swaqjax.bench {ceiling,env,train,all,capacity,update,stages} --robot go1|g1 ...`.

Three layers, each timed on its own so their ratios say where the time goes, on each MJX
implementation of `--impl` (`jax`, `warp`, or `auto`: warp on a CUDA GPU with warp-lang, else
jax) one after another in this process, e.g. `bench all --robot g1 --impl jax warp`:

* `ceiling` -- bare MJX physics on the env's own compiled model and heightfield: N robots
  (`jax.vmap(env.reset)` spawns, standing on their tiles), each control step draws PD targets
  q* = q0 + 0.25 N(0, 1) held for the step, and each of the `substeps` (4) physics steps
  recomputes tau = clip(kp (q* - q) - kd qdot, +-effort) (nominal gains, no domain
  randomisation) before `mjx.step`. No observations, rewards, pushes or resets. The upper bound
  on what the env can reach with this physics.
* `env` -- the full `LocomotionEnv.step` (pushes, 4 PD substeps with randomised gains and
  joint friction, contacts, 19 reward terms, observations, termination, curriculum, auto-reset)
  of `jax.vmap(env.step)` with random N(0, 1) actions.
* `train` -- whole PPO iterations (`swaqjax.train.make_chunk_fn`: rollout of T steps, GAE,
  target statistics, `num_epochs` x `num_minibatches` updates), split into the rollout
  (`rollout` + `bootstrap_value` alone, jitted) and the update (iteration - rollout; the update
  alone on a stored batch is also timed). `--seeds 1 3` also times 3 independent runs vmapped in
  one program (`swaqjax.train.train_seeds`), against the single run on the same card.

`update` times the update alone (`swaqjax.train.learn` on one stored rollout) under each
`--variants` entry (comma-separated ppo settings: `recurrence=scan|fused|cudnn`, `scan_unroll`,
`hoist_input`, `matmul_precision`; the first is the reference), and checks them: every variant
starts from the same state and batch, so results[] carry `max_param_diff` (largest parameter
difference from the first variant after the update) beside `max_param_step` (the update's
largest step), `update_s` and `over_first` (the first variant's seconds over this one's).
cuDNN needs a CUDA GPU; elsewhere its entry is an `error`.

`stages` cuts one MJX-JAX physics step (`mjx.step`, N settled states) into its six stages
(position, collision, constraint, velocity, solver, integrate) and times each as the difference
of two prefixes of the step, each prefix its own program, timed round-robin; results[]: stages
[{name, ms, share}], step_ms, sum_ms, matches_step (the last prefix equals `mjx.step`), the
constraint rows and contact slots (`swaqjax.bench.stages`).

`capacity` is no timing: `swaqjax.env.capacity.measure_capacity` (N envs on the top level of
every terrain column, random actions, `steps` control steps) gives the most contacts and
constraint rows per env that MJX-Warp's buffers must hold (`env.physics.nconmax`, `njmax`),
per terrain type, with the scene's bound and a suggested size (results[]: per_type, overall,
bound, capacity, suggested; defaults N = 256, K = 200 on a GPU).

JSON top level: command, robot, method, preset, system {device_kind, backend, platform,
num_local_devices, jax, jaxlib, mujoco, mujoco_mjx, warp, python, host, time, env_vars},
physics {impl, solver_iterations, ls_iterations, substeps, sim_dt, ctrl_dt, cone, sphere_feet,
leg_collisions, max_contacts, hfield_sphere} (of the first impl), impl (the impls measured, "auto" resolved), overrides (--set), seed, num_envs [N...],
steps (K), iterations, reps, compile_cache, warp_cache, notes [...], complete (false while
phases remain: the file is rewritten after each phase), results [...], table (the printed
text); `all` adds summary [per N and impl: rates and the env/ceiling, train/env, rollout/env
ratios, and ceiling_warp_steps_per_s, the Warp ceiling at that N] and summary_table; a scaling
sweep adds scaling [{mode, devices, baseline_devices, formula, num_envs, runs}].

The numbers (in `results[]`, one entry per phase, impl, N and device count; each entry also
names phase, impl, num_envs, steps or iterations, reps, devices, robot, physics):

* `compile_s`: `jit(f).lower(*args).compile()` seconds (tracing + XLA compilation).
* `warmup_s`: the first call of the compiled function (buffer allocation, autotuning leftovers;
  MJX-Warp builds or loads its CUDA kernels then); not part of the rate.
* warp results add `warp` {nconmax_per_env, naconmax, njmax, bound_nconmax, bound_njmax} (the
  buffers, see `swaqjax.env.backend`) and `warp_kernels` {first_call_extra_s = warmup_s - the
  median call, modules_compiled (new entries in Warp's kernel cache), cache_dir}: Warp's kernel
  compile time, apart from the rates. Warp's cache (`--warp-cache`, default runs/warp_cache)
  persists, so a second run loads the kernels instead of building them. A result whose data
  overflowed a Warp buffer carries `error` (the message names the size to set).
* a phase that cannot run (warp-lang missing) is an entry with `error` and no numbers.
* `seconds`: wall time of one timed call, `time.perf_counter` around the call and
  `jax.block_until_ready` of its output; `reps` (>= 2) calls after the warm-up, each continuing
  from the previous call's (donated) output. `median`, `min`, `max`, `spread` = (max - min) /
  median, and the list `all`.
* `ceiling` / `env`: `steps_per_s` = control steps per second summed over envs = N K / seconds
  (one control step = 20 ms of simulated time = `substeps` physics steps);
  `physics_steps_per_s` = that x substeps; `realtime_factor` = simulated s per wall s;
  `finite_qpos` (no NaN at the end); `memory` (as below).
* `train`: `transitions_per_s` = iterations x batch / seconds (batch = N x T), end to end;
  `iteration_s` = seconds / iterations; `rollout_s` (rollout + bootstrap value, same state);
  `update_s` = iteration_s - rollout_s (a difference of medians: noisy where the two are close);
  `update_alone_s` (GAE + statistics + update on a stored batch); `rollout_steps_per_s` =
  N T / rollout_s (env steps with policy inference);
  `peak_bytes_in_use`: the process-wide high-water mark of device 0 so far (`memory` holds it,
  bytes_in_use and bytes_limit; null where the backend gives no memory stats, e.g. CPU; in `all`
  it includes the earlier phases); `program_bytes`: XLA's memory analysis of the compiled chunk,
  per device (arguments + outputs + temporaries - aliased); `projected_6000`: wall-clock of
  the paper protocol (6000 iterations x 4096 x 24 transitions) at the measured
  `transitions_per_s` (ignores host logging/checkpoint time between chunks).
  `seeds`: the runs trained together (1: one run). For S > 1, `transitions_per_s` is the
  aggregate of the S runs (S x iterations x batch / seconds), `transitions_per_s_per_seed` the
  median over S, `projected_6000` the time of all S protocols, `over_single` the aggregate over
  the 1-seed median of the same N in this process (when `--seeds` lists 1); no rollout/update split.
* scaling (`--devices K1 K2 ... --scaling weak|strong`): weak keeps envs per device fixed
  (N_K = N x K), strong keeps the total N fixed; in both, efficiency_K = rate_K / (K / K0 x
  rate_K0) with K0 the smallest K (normally 1): 1.0 is perfect linear scaling of
  transitions/s with the device count (strong scaling: speed-up / K).

Progress goes to stderr (flushed: each phase can take minutes on a GPU); the table to stdout;
the JSON to `--json` (default runs/bench/<command>_<robot>_<timestamp>.json). On a CPU backend N,
K and the iteration count are capped so a run finishes; the JSON's `notes` says so.

Layout (the import graph flows down this list; `report` imports none of the benchmarks):

* `cli` -- the flags and `main` (`__main__` runs it); `runner` -- sizes, configs, the phase loop.
* `ceiling`, `env_bench`, `train_bench` (+ `scaling`: --devices sweeps), `capacity`, `stages` --
  one module per layer, each returning its result entry.
* `envs` (env cache, reset batches), `warp_stats` (Warp buffers, kernels, overflow), `system`
  (versions, physics settings), `timing` (compile / warm-up / timed calls, memory).
* `report` -- the tables, `all`'s summary and the JSON file.
"""

from swaqjax.bench.cli import main, parse_args
from swaqjax.bench.report import format_table
from swaqjax.bench.runner import CPU_CAPS, resolve_sizes
from swaqjax.bench.scaling import scaling_efficiency
from swaqjax.bench.system import warp_available
from swaqjax.bench.train_bench import bench_train, seeds_over_single
from swaqjax.bench.update_bench import DEFAULT_VARIANTS, bench_update, variant_overrides

__all__ = ["CPU_CAPS", "DEFAULT_VARIANTS", "bench_train", "bench_update", "format_table", "main", "parse_args",
           "resolve_sizes", "scaling_efficiency", "seeds_over_single", "variant_overrides", "warp_available"]
