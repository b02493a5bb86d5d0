"""Learned stages (paper, "Waypoint generation model" and "Reasoning model").

- `waypoints`: the conditional Gaussian MLP waypoint generator, its training by
  reward-weighted maximum likelihood and the `neural` waypointer of the pipeline.

Nothing here is imported at package import time: torch is loaded only by the modules
that need it.
"""
