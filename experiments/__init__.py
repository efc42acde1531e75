"""Levers tried on cdrl and not adopted: trainers kept runnable beside the library, not part of it
(README.md here; their results are in docs/training.md). Importing this package registers their
trainers with cdrl (:mod:`experiments.agents`); ``python -m experiments`` is cdrl's command line
with them."""

from experiments import agents as agents
