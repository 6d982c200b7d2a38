"""Recurrent PPO with reconstruction: rollout, GAE, losses, update."""
