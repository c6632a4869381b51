"""What the command-line scripts share: the help formatter and the flags several scripts take."""

from __future__ import annotations

import argparse

__all__ = [
    "HelpFormatter",
    "add_backend_flags",
    "add_exploration_env_flags",
    "script_parser",
]


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Every flag's default in ``--help`` and the description's line breaks kept.

    A default of ``None`` or ``False`` (an unset option, a switch that is off) is not shown: the
    help says what leaving the option out does.
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


def script_parser(
    doc: str | None, prog: str | None = None, *, whole_doc: bool = False
) -> argparse.ArgumentParser:
    """A script's parser: its description is the module docstring's first paragraph (the whole
    docstring with ``whole_doc``), every default shown (:class:`HelpFormatter`)."""
    text = doc or ""
    return argparse.ArgumentParser(
        prog=prog,
        description=text if whole_doc else text.split("\n\n")[0],
        formatter_class=HelpFormatter,
    )


def add_exploration_env_flags(p: argparse.ArgumentParser) -> None:
    """The ``TactileExploration-v0`` settings a run chooses: mesh up axis, grid, candidates,
    initial touches, touch model (the env's defaults)."""
    p.add_argument(
        "--up-axis",
        choices=("x", "y", "z"),
        default=None,
        help="up axis of mesh files (the Stanford bunny, Spot, the armadillo and the Utah teapot "
        "files are y-up); unset: read as z-up, with a warning if a mesh looks y-up",
    )
    p.add_argument("--R", type=int, default=32, help="GPIS grid resolution per axis (thesis: 41)")
    p.add_argument("--K", type=int, default=128, help="candidate touch points per step")
    p.add_argument(
        "--initial",
        choices=("axes", "extremes"),
        default="axes",
        help="the six initial contacts before the policy: axes (touches from above, from +-x "
        "and +-y at mid height, and the bottom point on the table: what a robot can do) or "
        "extremes (the object's true extreme points, as in the thesis's simulations)",
    )
    p.add_argument(
        "--touch-model",
        choices=("ray", "physics"),
        default="ray",
        help="ray: the touch line is cast against the object (fast); physics: the WAM arm "
        "executes each touch in MuJoCo and the contact comes from the simulation",
    )


def add_backend_flags(p: argparse.ArgumentParser, unit: str, default_workers: int) -> None:
    """``--workers``, ``--backend`` and ``--address``: where the ``unit``s (episodes...) run."""
    p.add_argument(
        "--workers",
        type=int,
        default=default_workers,
        help=f"parallel {unit}s (with --backend ray and no --address: the local runtime's CPUs)",
    )
    p.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help=f"local: --workers processes on this machine; ray: one Ray task (1 CPU) per {unit} "
        "on a Ray runtime (the 'ray' extra)",
    )
    p.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the Ray cluster to use (HOST:PORT of `ray start --head`, or "
        "auto); unset: a local Ray runtime with --workers CPUs",
    )
