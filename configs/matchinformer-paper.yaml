# MatchInformer at the published size (about 2.5 M parameters; the paper gives no layer sizes —
# these are occplan's choice, docs/model.md): SceneInformer's structure at half its width.
variant: matchinformer
d_model: 128
heads: 4
feedforward_width: 256
encoder_layers: 3
decoder_layers: 2
dropout: 0.1
agent_mlp_hidden: [256, 256, 256]
polyline_point_widths: [64, 128, 512]
polyline_pooled_hidden: [128]
anchor_mlp_hidden: [128, 128, 128, 128]
token_mlp_width: 256
token_mlp_hidden: [256, 256]
trajectory_head_hidden: [512, 512]
mode_head_hidden: [128, 128]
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
