#!/usr/bin/python3
"""Trains the published ReMAP-DP policy on a tabletop dataset of `remapdp record-dataset`.

    REMAPDP_PUBLISHED=... REMAPDP_DINOV2=... tools/train/train_tabletop.py \
        --dataset tabletop.zarr --run-dir runs/tabletop [--seed S] [--minutes M] [--steps N]

Run by hand, never by CI (docs/training.md). The policy is the published training workspace's,
built from the published cfg with a tools/train cfg merged over it; the dataset is read by
the published ManiSkillDataset and its get_normalizer. The frozen DINOv2 stream's tokens are cached
per distinct input (one dataset frame and view) instead of being recomputed every step.
Checkpoints are the workspace's own (save_checkpoint: cfg, state_dicts, pickles), written to
RUN_DIR/checkpoints/latest.ckpt every --checkpoint-every steps and on exit, SIGINT or the end of
the --minutes budget; a run dir with a checkpoint is resumed from it. Every step's randomness is
drawn from (seed, step), so a resumed run takes the steps an uninterrupted one would.
"""
import argparse
import hashlib
import math
import os
import signal
import sys
import time

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "published"))
import published_env  # noqa: E402  (paths and stand-ins first)
from omegaconf import OmegaConf  # noqa: E402

import published_cfg  # noqa: E402

CONFIG = os.path.join(HERE, "tabletop_pmp.yaml")
TASK = "beat_block_hammer"
# What a resumed run must share with the run that wrote its checkpoint.
RESUMED_AS_SAVED = ("task.dataset.zarr_path", "training.seed", "name")


def compose_cfg(config, dataset, seed):
    """The cfg hydra composes for `train.py --config-name=C task=TASK`, C the config's
    `published_config`, with the config merged last and its observation keys replacing the task
    yaml's, resolved as train.py resolves it."""
    overrides = OmegaConf.load(config)
    base = overrides.pop("published_config")
    cfg = published_cfg.compose_train_cfg(TASK, overrides, config_name=base)
    cfg.task.shape_meta.obs = overrides.task.shape_meta.obs
    cfg.task.dataset.zarr_path = os.path.abspath(dataset)
    cfg.training.seed = seed
    return published_cfg.resolve(cfg, now=lambda pattern: time.strftime(pattern, time.gmtime()))


def use_dinov2_sizes(cfg):
    """The hub stand-in builds DINOv2 at the cfg's sizes, its position grid the hub's (518 px)."""
    d = cfg.policy.obs_encoder.rgb_model
    published_env.dinov2_sizes = {"embed_dim": d.embed_dim, "depth": d.depth, "num_heads": d.num_heads,
                                  "mlp_ratio": d.mlp_dim / d.embed_dim, "img_size": 518}


class TokenCache:
    """The frozen DINOv2 backbones' get_intermediate_layers, cached by the bytes of each image it is
    given. Its input is already the published preprocessing's output, batch-wide decisions included,
    so an entry is reused only for exactly the input it was computed from."""

    def __init__(self, policy):
        encoder = policy.obs_encoder
        self.entries = {key: {} for key in encoder.rgb_keys}
        self.hits = self.misses = 0
        self.enabled = False
        for key, entries in self.entries.items():
            backbone = encoder.key_model_map[key].backbone
            backbone.get_intermediate_layers = self._cached(backbone.get_intermediate_layers, entries)

    def _cached(self, compute, entries):
        def get_intermediate_layers(x, n=1, **kwargs):
            if not self.enabled or n != 1 or kwargs:
                return compute(x, n, **kwargs)
            keys = [hashlib.blake2b(memoryview(image.contiguous().numpy()).cast("B"), digest_size=16).digest()
                    for image in x.detach()]
            unique = {}  # key -> the first image of the batch with it, for the keys not cached yet
            for i, key in enumerate(keys):
                if key not in entries:
                    unique.setdefault(key, i)
            if unique:
                with torch.no_grad():
                    tokens = compute(x[list(unique.values())], 1)[0]
                entries.update(zip(unique, tokens))
            self.misses += len(unique)
            self.hits += len(keys) - len(unique)
            return (torch.stack([entries[k] for k in keys]),)
        return get_intermediate_layers

    def size(self):
        return sum(len(e) for e in self.entries.values())


def lr_lambda(warmup, total):
    """diffusers' cosine schedule with warm-up (get_cosine_schedule_with_warmup, one half-cycle)."""
    def factor(step):
        if step < warmup:
            return step / max(1, warmup)
        progress = (step - warmup) / max(1, total - warmup)
        return max(0.0, 0.5 * (1.0 + math.cos(math.pi * min(progress, 1.0))))
    return factor


class Trainer:
    def __init__(self, cfg, run_dir, log):
        from diffusion_policy.workspace.train_dp_robotwin_workspace import TrainDiffusionUnetImageWorkspace
        from diffusion_policy.dataset.pmp_dataset import ManiSkillDataset
        from diffusion_policy.model.diffusion.ema_model import EMAModel
        use_dinov2_sizes(cfg)
        self.cfg = cfg
        self.log = log
        self.workspace = TrainDiffusionUnetImageWorkspace(cfg, output_dir=run_dir)
        self.checkpoint = str(self.workspace.get_checkpoint_path())
        if os.path.isfile(self.checkpoint):
            saved = self.workspace.load_checkpoint(path=self.checkpoint)["cfg"]
            for key in RESUMED_AS_SAVED:
                if OmegaConf.select(saved, key) != OmegaConf.select(cfg, key):
                    sys.exit(f"train_tabletop: {self.checkpoint} was trained with {key} "
                             f"{OmegaConf.select(saved, key)}, not {OmegaConf.select(cfg, key)}")
            log(f"resumed from {self.checkpoint} at step {self.workspace.global_step}")
        d = cfg.task.dataset
        self.dataset = ManiSkillDataset(d.zarr_path, horizon=d.horizon, pad_before=d.pad_before,
                                        pad_after=d.pad_after, seed=d.seed, val_ratio=d.val_ratio,
                                        max_train_episodes=d.max_train_episodes)
        # The sampler's own option to read only the observed frames of a key (the rest it fills
        # with NaN, which the policy never reads); the uint8 planes, small and not NaN-able, are read whole.
        buffer = self.dataset.replay_buffer
        self.dataset.sampler.key_first_k = {key: int(cfg.n_obs_steps) for key in buffer.keys()
                                            if key != "action" and buffer[key].dtype != np.uint8}
        self.batch_size = int(cfg.dataloader.batch_size)
        if len(self.dataset) < self.batch_size:
            sys.exit(f"train_tabletop: {d.zarr_path} has {len(self.dataset)} training samples, "
                     f"fewer than a batch of {self.batch_size}")
        model = self.workspace.model
        if self.workspace.global_step == 0:
            normalizer = self.dataset.get_normalizer()
            model.set_normalizer(normalizer)
            self.workspace.ema_model.set_normalizer(normalizer)
        self.ema = EMAModel(model=self.workspace.ema_model, **{k: v for k, v in cfg.ema.items() if k != "_target_"})
        self.ema.optimization_step = self.workspace.global_step  # the published workspace restarts it
        self.lr_scheduler = torch.optim.lr_scheduler.LambdaLR(
            self.workspace.optimizer, lr_lambda(cfg.training.lr_warmup_steps, cfg.training.num_train_steps),
            last_epoch=self.workspace.global_step - 1)
        self.tokens = TokenCache(model)
        model.train()

    def steps_per_epoch(self):
        return len(self.dataset) // self.batch_size

    def seed_step(self, step):
        torch.manual_seed(int(self.cfg.training.seed) * 1_000_003 + step)

    def batch(self, step):
        """The step's batch: epoch e visits the samples in the order of permutation (seed, e)."""
        epoch, index = divmod(step, self.steps_per_epoch())
        order = np.random.default_rng([int(self.cfg.training.seed), epoch]).permutation(len(self.dataset))
        samples = [self.dataset[int(i)] for i in order[index * self.batch_size:(index + 1) * self.batch_size]]
        batch = torch.utils.data.default_collate(samples)
        # The policy normalises every key and frame it is given, then reads the cfg's keys and the
        # first n_obs_steps frames: the rest are dropped first, which leaves the loss as it was.
        n_obs = int(self.cfg.n_obs_steps)
        batch["obs"] = {k: v[:, :n_obs] for k, v in batch["obs"].items() if k in self.cfg.shape_meta.obs}
        return batch

    def loss(self, batch, step):
        self.seed_step(step)
        return self.workspace.model.compute_loss(batch)

    def step(self):
        ws = self.workspace
        step = ws.global_step
        loss = self.loss(self.batch(step), step)
        loss.backward()
        ws.optimizer.step()
        ws.optimizer.zero_grad()
        self.lr_scheduler.step()
        self.ema.step(ws.model)
        ws.global_step = step + 1
        ws.epoch = ws.global_step // self.steps_per_epoch()
        return loss.item()

    def save(self):
        """save_checkpoint to a temporary file, then renamed: an interrupted write leaves the last one."""
        partial = self.checkpoint + ".partial"
        self.workspace.save_checkpoint(path=partial, use_thread=False)
        os.replace(partial, self.checkpoint)
        self.log(f"checkpoint {self.checkpoint} at step {self.workspace.global_step}")


def slice_batch(batch, part):
    return {k: slice_batch(v, part) if isinstance(v, dict) else v[part] for k, v in batch.items()}


def check_token_cache(trainer, step):
    """One batch's loss with DINOv2 run and with its tokens from the cache, the cache filled from the
    batch's two halves (other batch compositions), with the same noise, timesteps and dropout.
    Returns both losses and how many of the batch's images the cache supplied."""
    batch = trainer.batch(step)
    half = trainer.batch_size // 2
    with torch.no_grad():
        trainer.tokens.enabled = True
        for part in (slice(0, half), slice(half, None)):
            trainer.loss(slice_batch(batch, part), step)
        before = trainer.tokens.hits
        cached = trainer.loss(batch, step).item()
        supplied = trainer.tokens.hits - before
        trainer.tokens.enabled = False
        direct = trainer.loss(batch, step).item()
    return cached, direct, supplied


def time_steps(trainer, pairs):
    """Wall-clock and CPU seconds of training steps, taken in turn with the cache (filled first) and
    without, so that a shared machine's load falls on both alike: {cached: [(wall, cpu), ...]}.
    The CPU time (all threads) is what other processes on the machine disturb least."""
    first = trainer.workspace.global_step
    trainer.tokens.enabled = True
    with torch.no_grad():
        for s in range(first, first + 2 * pairs, 2):
            trainer.loss(trainer.batch(s), s)
    seconds = {True: [], False: []}
    for _ in range(pairs):
        for cached in (True, False):
            trainer.tokens.enabled = cached
            wall, cpu = time.perf_counter(), time.process_time()
            trainer.step()
            seconds[cached].append((time.perf_counter() - wall, time.process_time() - cpu))
    return seconds


def logger(path):
    def log(message):
        line = f"{time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime())} {message}"
        print(line, file=sys.stderr, flush=True)
        with open(path, "a") as f:
            print(line, file=f)
    return log


def train(trainer, args):
    ws = trainer.workspace
    trainer.tokens.enabled = not args.no_token_cache
    stop = []
    signal.signal(signal.SIGINT, lambda *_: stop.append("SIGINT"))
    signal.signal(signal.SIGTERM, lambda *_: stop.append("SIGTERM"))
    deadline = time.monotonic() + 60 * args.minutes if args.minutes else math.inf
    goal = args.steps if args.steps is not None else int(trainer.cfg.training.num_train_steps)
    losses, window = [], time.monotonic()
    saved_at = None
    while ws.global_step < goal and not stop:
        losses.append(trainer.step())
        step = ws.global_step
        if step % args.log_every == 0 or step == goal:
            seconds = (time.monotonic() - window) / len(losses)
            trainer.log(f"step {step} loss {np.mean(losses):.5f} lr {trainer.lr_scheduler.get_last_lr()[0]:.3g} "
                        f"{seconds:.2f} s/step, tokens cached {trainer.tokens.size()} "
                        f"(hits {trainer.tokens.hits}, misses {trainer.tokens.misses})")
            losses, window = [], time.monotonic()
        if step % args.checkpoint_every == 0:
            trainer.save()
            saved_at = step
        if time.monotonic() > deadline:
            stop.append(f"the {args.minutes}-minute budget")
    if saved_at != ws.global_step:
        trainer.save()
    trainer.log(f"stopped at step {ws.global_step}" + (f" ({stop[0]})" if stop else ""))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", required=True, help="zarr of `remapdp record-dataset`")
    parser.add_argument("--run-dir", required=True, help="checkpoints/latest.ckpt and train.log go here")
    parser.add_argument("--config", default=CONFIG, help="the cfg merged over the published one "
                        "(default: tools/train/tabletop_pmp.yaml; tabletop.yaml: the whole architecture)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, help="stop at this global step (default: training.num_train_steps)")
    parser.add_argument("--minutes", type=float, help="time budget; a checkpoint is written when it ends")
    parser.add_argument("--checkpoint-every", type=int, default=100)
    parser.add_argument("--log-every", type=int, default=10)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--no-token-cache", action="store_true", help="run DINOv2 every step")
    parser.add_argument("--check-token-cache", action="store_true",
                        help="compare one batch's loss with and without the cache, then exit")
    parser.add_argument("--time-steps", type=int, metavar="N",
                        help="time N steps with the cache and N without, in turn, then exit (nothing is saved)")
    args = parser.parse_args()
    if not os.path.isdir(args.dataset):
        sys.exit(f"train_tabletop: --dataset {args.dataset}: no such zarr folder")
    torch.set_num_threads(args.threads)
    os.makedirs(os.path.join(args.run_dir, "checkpoints"), exist_ok=True)
    log = logger(os.path.join(args.run_dir, "train.log"))
    cfg = compose_cfg(args.config, args.dataset, args.seed)
    trainer = Trainer(cfg, os.path.abspath(args.run_dir), log)
    if args.check_token_cache:
        cached, direct, supplied = check_token_cache(trainer, trainer.workspace.global_step)
        difference = abs(cached - direct)
        log(f"token cache check: loss {cached:.8f} cached ({supplied} images from the cache), "
            f"{direct:.8f} with DINOv2 run, |difference| {difference:.3g}")
        sys.exit(0 if supplied > 0 and difference <= 1e-5 else 1)
    if args.time_steps:
        for cached, seconds in time_steps(trainer, args.time_steps).items():
            wall, cpu = np.array(seconds).T
            log(f"step time, batch {trainer.batch_size}, {args.threads} threads, tokens "
                f"{'cached' if cached else 'computed'}: wall median {np.median(wall):.2f} s (min {wall.min():.2f}), "
                f"CPU median {np.median(cpu):.2f} s (min {cpu.min():.2f}), {len(wall)} steps")
        return
    train(trainer, args)


if __name__ == "__main__":
    main()
