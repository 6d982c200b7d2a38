"""`env.physics.max_contacts`: MJX-JAX keeps only the K deepest contacts of each condim group, so
its constraint and solver stages carry 4K rows instead of every allocated slot's. An inactive
contact is a zero row, so with K at or above the most contacts active at once a G1 moves as it
does without the cap (up to the order of float sums), and the env says when the K kept slots
were all active (`physics/contacts_capped`: the shallowest may have been dropped).

`env.physics.hfield_sphere = "nearest"` (one contact per foot sphere, env/terrain_contact.py)
caps the contacts at one slot per sphere (8 for the G1) without ever dropping one, and lands the
G1 as MJX's prisms do.

A G1 on sphere feet (32 slots) landing from its spawn on flat ground under zero actions, 2 envs,
10 control steps; one compile per setting (~15-25 s each on a 2-core CPU).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from swaqjax.config import apply_overrides, preset
from swaqjax.env.locomotion import LocomotionEnv
from swaqjax.robots import get_robot

N, STEPS = 2, 10
CONVERGED = 20  # Newton iterations: the solution, not the 2 iterations' approximation of it (see the test)


def _landing(max_contacts: int, solver: int = 2, hfield_sphere: str = "prisms") -> dict[str, np.ndarray]:
    """[STEPS, N, ...] qpos and the contact metrics of two G1s landing on flat ground."""
    cfg = apply_overrides(preset("g1", name="smoke"), [
        f"env.num_envs={N}", "env.physics.impl=jax", "env.randomization.enabled=false",
        f"env.physics.max_contacts={max_contacts}", f"env.physics.solver_iterations={solver}",
        f"env.physics.ls_iterations={2 * solver}", f"env.physics.hfield_sphere={hfield_sphere}"])
    env = LocomotionEnv(get_robot("g1"), cfg.env)
    flat = int(np.flatnonzero(env.grid.col_types == 0)[0])
    state = jax.vmap(env.reset_on)(jax.random.split(jax.random.key(0), N), jnp.zeros(N, jnp.int32),
                                   jnp.full(N, flat, jnp.int32))

    @jax.jit
    def land(state):
        def one(s, _):
            s = jax.vmap(env.step)(s, jnp.zeros((N, env.action_size)))
            return s, (s.data.qpos, s.metrics["physics/contacts"], s.metrics["physics/contacts_capped"])

        return jax.lax.scan(one, state, None, length=STEPS)[1]

    qpos, contacts, capped = jax.device_get(land(state))
    return {"slots": env.em.capacity_bound.nconmax, "rows": env.em.capacity_bound.njmax, "qpos": qpos,
            "contacts": contacts, "capped": capped, "capped_groups": env.em.capped_slots.shape[0]}


@pytest.fixture(scope="module")
def uncapped():
    return _landing(0, CONVERGED)


def test_a_cap_above_the_active_contacts_changes_nothing(uncapped):
    capped = _landing(24, CONVERGED)
    assert uncapped["slots"] == 32 and capped["slots"] == 24
    most = uncapped["contacts"].max()
    assert 8 < most <= 24  # both feet down: more than one contact per sphere, fewer than the cap
    np.testing.assert_array_equal(capped["contacts"], uncapped["contacts"])
    np.testing.assert_allclose(capped["qpos"], uncapped["qpos"], atol=1e-4)
    assert not capped["capped"].any() and not uncapped["capped"].any()


def test_a_cap_below_them_is_flagged_on_the_steps_it_fills(uncapped):
    small = _landing(6)
    assert small["contacts"].max() <= 6
    filled = small["capped"] > 0
    assert filled.any()
    np.testing.assert_array_equal(filled, small["contacts"] >= 6)  # flagged exactly where all 6 are active
    assert not (uncapped["contacts"][~filled.any(axis=1)] > 6).any()  # steps of no flag had no more to keep


def test_one_contact_per_sphere_lands_the_g1_as_the_prisms_do(uncapped):
    nearest = _landing(0, CONVERGED, "nearest")
    assert (nearest["slots"], nearest["rows"], uncapped["rows"]) == (8, 45, 141)
    assert nearest["capped_groups"] == 0  # one contact a sphere at most: the 8 slots drop none
    assert 4 <= nearest["contacts"].max() <= 8 < uncapped["contacts"].max()  # the prisms' 2-4 a sphere at cell edges
    assert not nearest["capped"].any()
    # the same landing to a few millimetres: the base and every joint (the prisms' extra contacts
    # are nearly coincident, so they change how stiff a foot's contact is, not where it holds)
    np.testing.assert_allclose(nearest["qpos"][..., 2], uncapped["qpos"][..., 2], atol=3e-3)
    np.testing.assert_allclose(nearest["qpos"][..., 7:], uncapped["qpos"][..., 7:], atol=0.03)
