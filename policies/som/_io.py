"""Atomic, versioned ``.npz`` files (shared with the env layer: :mod:`tactile_envs.io`)."""

from tactile_envs.io import atomic_save_npz, load_versioned_npz

__all__ = ["atomic_save_npz", "load_versioned_npz"]
