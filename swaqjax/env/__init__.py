"""Brax-style functional MJX locomotion env."""

from swaqjax.env.locomotion import METRIC_KEYS, LocomotionEnv

__all__ = ["LocomotionEnv", "METRIC_KEYS"]
