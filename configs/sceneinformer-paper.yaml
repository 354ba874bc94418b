# SceneInformer (the baseline) at the published size (sceneinformer.md; about 11.35 M parameters
# there). Layer sizes as published; M = 6 modes (published K = 7) and 40 x (x, y) per mode
# (published 41 x 5 with Gaussian parameters): 10.37 M parameters here (docs/model.md).
variant: sceneinformer
d_model: 256
heads: 4
feedforward_width: 512
encoder_layers: 3
decoder_layers: 2
dropout: 0.1
agent_mlp_hidden: [512, 512, 512]
polyline_point_widths: [64, 128, 1024]
polyline_pooled_hidden: [256]
anchor_mlp_hidden: [256, 256, 256, 256]
token_mlp_width: 512
token_mlp_hidden: [512, 512, 512]
trajectory_head_hidden: [1024, 1024, 1024]
mode_head_hidden: [256, 256]
class_head_hidden: [128, 128]
position_head_hidden: [128, 128]
num_modes: 6
heading_decoupling: true
trajectory_loss: true
lambda_pos: 1.0
lambda_class: 3.0
omega_class: 1.0
omega_pos: 1.0
omega_traj: 1.0
no_class_weight: 0.1
sceneinformer_class_weights: [1, 50]
# The published schedule: AdamW, peak 1e-4, 10 k warm-up steps, batch 20 (10 x 2 accumulated),
# clip 1.0, seed 23.
train:
  steps: 500000
  batch_size: 20
  lr_peak: 1.0e-4
  warmup_steps: 10000
  weight_decay: 0.01
  grad_clip_norm: 1.0
  validation_interval: 10000
  checkpoint_interval: 10000
  seed: 23
