"""The training cfg as hydra composes it for the published `train.py --config-name=NAME task=TASK`:
NAME's `defaults` list followed in order (`_self_` the file itself, another config's name that
config composed the same way, `task` the task yaml under `task`, TASK replacing the default's
name), `defaults` and hydra's own settings dropped (they are not part of the job's cfg). Import
published_env first, which finds the checkout.
"""
import os

from omegaconf import OmegaConf

import published_env


def _config_dir():
    return os.path.join(published_env.PUBLISHED, "diffusion_policy", "config")


def _compose(name, task):
    node = OmegaConf.load(os.path.join(_config_dir(), f"{name}.yaml"))
    defaults = node.pop("defaults", ["_self_"])
    parts = []
    for entry in defaults:
        if entry == "_self_":
            parts.append(node)
        elif isinstance(entry, str):
            parts.append(_compose(entry, task))
        else:
            (group, _default_task), = entry.items()
            if group != "task":
                raise ValueError(f"published_cfg: {name}.yaml: defaults group {group!r} is not handled")
            parts.append({"task": OmegaConf.load(os.path.join(_config_dir(), "task", f"{task}.yaml"))})
    return OmegaConf.merge(*parts)


def compose_train_cfg(task, *overrides, config_name="train_dp_robotwin"):
    """The composed cfg, unresolved, with `overrides` (dicts or cfgs) merged last."""
    cfg = OmegaConf.merge(_compose(config_name, task), *overrides)
    cfg.pop("hydra")
    return cfg


def resolve(cfg, now):
    """Resolves cfg in place as train.py does, with its `eval` and `now` resolvers; `now(pattern)`
    gives the run's time (the published cfgs put it in the output dir's name)."""
    for name, resolver in (("eval", eval), ("now", now)):
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, resolver)
    OmegaConf.resolve(cfg)
    return cfg
