"""``python -m cdrl``: see :mod:`cdrl.simulate`."""

from cdrl.simulate import main

if __name__ == "__main__":
    main()
