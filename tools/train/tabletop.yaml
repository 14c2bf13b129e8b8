# The tabletop task's training cfg with the whole published architecture (docs/training.md):
# train_tabletop.py merges it over the published dp.yaml, task/beat_block_hammer.yaml (under `task`)
# and train_dp_robotwin.yaml, in hydra's order, so every key not named here is the published one.
published_config: train_dp_robotwin
name: tabletop-rgbpmp-frozen

task:
  name: Tabletop
  shape_meta:
    obs:
      xy_plane: {shape: [84, 84, 3], type: rgb}
      xz_plane: {shape: [84, 84, 3], type: rgb}
      yz_plane: {shape: [84, 84, 3], type: rgb}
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
    # DINOv2 at half ViT-S/14's width (heads of 64 as in ViT-S) and 2 of its 12 blocks, so that the
    # converted model (the three frozen copies stored once) stays under 60 MB beside this U-Net.
    # get_rgb_model ignores these keys; the trainer builds the hub model at these sizes and
    # remapdp-convert reads them.
    rgb_dim: 192
    rgb_model: {embed_dim: 192, depth: 2, num_heads: 3, mlp_dim: 768}
    pointmap_cfg: {img_size: 84, patch_size: 14, embed_dim: 128, depth: 2, num_heads: 4}
    freeze_rgb: true

dataloader:
  batch_size: 32

optimizer:
  lr: 3.0e-4

training:
  device: cpu
  seed: 0
  lr_warmup_steps: 100
  num_train_steps: 1500  # the cosine schedule's length, sized to the time budget (docs/training.md)
