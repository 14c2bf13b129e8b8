# The tabletop task's PointMap-only training cfg (docs/training.md): the published dp_pmp.yaml,
# task/beat_block_hammer.yaml under `task`, then this file, in hydra's order, so every key not
# named here is the published one. The task's observation keys replace the task yaml's.
published_config: dp_pmp
name: tabletop-pmp

task:
  name: Tabletop
  shape_meta:
    obs:
      pmp_xy_plane: {shape: [84, 84, 3], type: pointmap}
      pmp_xz_plane: {shape: [84, 84, 3], type: pointmap}
      pmp_yz_plane: {shape: [84, 84, 3], type: pointmap}
      agent_pos: {shape: [4], type: low_dimx}  # grasp point x, y, z, opening
    action: {shape: [4]}                       # target x, y, z, gripper
  dataset:
    zarr_path: null  # --dataset
    val_ratio: 0.0
    max_train_episodes: null

horizon: 16
n_obs_steps: 2
n_action_steps: 8

policy:
  diffusion_step_embed_dim: 64
  down_dims: [64, 128, 256]
  obs_encoder:
    # SpatialEncoder builds rgb_model whether or not a key uses it (the published comment says it
    # never runs): the hub stand-in builds it at these sizes, so that checkpoints carry little of it.
    rgb_model: {embed_dim: 64, depth: 1, num_heads: 1, mlp_dim: 256}
    pointmap_cfg: {img_size: 84}

dataloader:
  batch_size: 64

optimizer:
  lr: 3.0e-4

training:
  device: cpu
  seed: 0
  lr_warmup_steps: 100
  num_train_steps: 2000  # the cosine schedule's length, sized to the time budget (docs/training.md)
