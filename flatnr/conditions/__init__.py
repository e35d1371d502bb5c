"""Real conditions: what the plant does that the model does not.

:mod:`~flatnr.conditions.plants` (limits, windup, noise, delay and plants other than the
model) and :mod:`~flatnr.conditions.barriers` (the safety filter: high-order control barrier
functions on the flat chain).
"""
