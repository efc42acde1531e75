"""``python -m experiments``: register the experiments' trainers, then run cdrl's command line
(``python -m experiments train --algo ppo ...``, ``python -m experiments evaluate --policy RUN``)."""

import experiments.agents  # noqa: F401  (registers the trainers)
from cdrl.cli import main

if __name__ == "__main__":
    main(prog="python -m experiments")
