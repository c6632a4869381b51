"""Packaged MJCF assets (installed as ``tactile_envs.assets``)."""
