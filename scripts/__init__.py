"""Command-line entry points (installed as ``tactile_scripts``)."""
