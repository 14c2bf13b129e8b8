"""Importable for the published training workspace; logging is never called on inference paths."""


def init(*args, **kwargs):
    raise RuntimeError("wandb stand-in: training logging is not available")
