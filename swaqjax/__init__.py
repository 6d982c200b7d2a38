"""swaqjax: a pure-JAX trainer for blind legged locomotion with privileged representation shaping (SWAQ)."""

__version__ = "0.1.0"
