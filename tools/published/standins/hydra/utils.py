"""hydra.utils.instantiate and get_class as hydra 1.2 applies them to the published configs: a node
with `_target_` becomes a call of that class or function with its other entries as keyword
arguments, nodes with a `_target_` of their own built first; other nested nodes are passed as
OmegaConf containers (hydra's default `_convert_: none`); keyword overrides are passed as given."""
import importlib

from omegaconf import DictConfig, OmegaConf


def get_class(path):
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


def _argument(value):
    if isinstance(value, DictConfig) and "_target_" in value:
        return instantiate(value)
    return value


def instantiate(config, **overrides):
    if not isinstance(config, DictConfig):
        config = OmegaConf.create(config)
    OmegaConf.resolve(config)
    kwargs = {key: _argument(config[key]) for key in config if key != "_target_"}
    kwargs.update(overrides)
    return get_class(config["_target_"])(**kwargs)
