# MatchInformer "w/o yaw" ablation (the paper's Table II): matchinformer-small with trajectory
# displacements predicted directly in the ego frame (no rotation by the predicted heading).
variant: matchinformer
d_model: 64
heads: 4
feedforward_width: 128
encoder_layers: 2
decoder_layers: 2
dropout: 0.0  # every generated sample is seen once: no overfitting to guard against (docs/model.md)
agent_mlp_hidden: [128, 128]
polyline_point_widths: [32, 64]
polyline_pooled_hidden: [64]
anchor_mlp_hidden: [64, 64]
token_mlp_width: 128
token_mlp_hidden: [128]
trajectory_head_hidden: [256]
mode_head_hidden: [64]
class_head_hidden: [64]
position_head_hidden: [64]
num_modes: 6
heading_decoupling: false
trajectory_loss: true
lambda_pos: 1.0
lambda_class: 3.0
omega_class: 10.0  # as matchinformer-small.yaml
omega_pos: 1.0
omega_traj: 1.0
no_class_weight: 0.1
sceneinformer_class_weights: [1, 50]
train:
  steps: 10000
  batch_size: 8
  lr_peak: 5.0e-4
  warmup_steps: 500
  weight_decay: 0.01
  grad_clip_norm: 1.0
  validation_interval: 500
  checkpoint_interval: 1000
  seed: 23
