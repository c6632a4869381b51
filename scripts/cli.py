"""What every command-line script shares: the help formatter."""

from __future__ import annotations

import argparse

__all__ = ["HelpFormatter"]


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Every flag's default in ``--help`` and the description's line breaks kept.

    A default of ``None`` or ``False`` (an unset option, a switch that is off) is not shown: the
    help says what leaving the option out does.
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)
