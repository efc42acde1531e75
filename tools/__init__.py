"""The maintainers' offline tools, run from the repository root (``python -m tools.…``); not
part of the installed library."""
