"""``python -m cdrl``: the command line, see :mod:`cdrl.cli`."""

from cdrl.cli import main

if __name__ == "__main__":
    main()
