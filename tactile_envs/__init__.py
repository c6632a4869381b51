"""tactile-envs: Gymnasium environments for tactile shape estimation and task-oriented grasping.

Layers (imports point down only)::

    scripts/  ->  policies/  ->  tactile_envs.envs  ->  tactile_envs.sim  ->  tactile_envs.objects
                                                                           ->  tactile_envs.gpis

The physics-free core (:mod:`tactile_envs.gpis`, :mod:`tactile_envs.objects`) never imports MuJoCo
or Gymnasium, so the thesis algorithms can be used and tested on their own.
"""

from __future__ import annotations

__version__ = "0.1.0"

ENV_IDS: tuple[str, ...] = ()
