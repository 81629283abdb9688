"""Gymnasium environments over the whole stack (``ers7/Acquisition-v0``,
``ers7/AcquisitionPolicy-v0``): :mod:`lab.gym.envs` registers them when imported."""
