"""The training cfg as hydra composes it for the published
`train.py --config-name=train_dp_robotwin task=TASK`: dp.yaml, then the task yaml under `task`,
then train_dp_robotwin.yaml, their `defaults` and hydra's own settings dropped (they are not part
of the job's cfg). Import published_env first, which finds the checkout.
"""
import os

from omegaconf import OmegaConf

import published_env


def compose_train_cfg(task, *overrides):
    """The composed cfg, unresolved, with `overrides` (dicts or cfgs) merged last."""
    config = os.path.join(published_env.PUBLISHED, "diffusion_policy", "config")
    dp = OmegaConf.load(os.path.join(config, "dp.yaml"))
    task_cfg = OmegaConf.load(os.path.join(config, "task", f"{task}.yaml"))
    train = OmegaConf.load(os.path.join(config, "train_dp_robotwin.yaml"))
    for node in (dp, train):
        node.pop("defaults")
    cfg = OmegaConf.merge(dp, {"task": task_cfg}, train, *overrides)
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
