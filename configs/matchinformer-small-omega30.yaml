# MatchInformer, small, with the class term weighted 30 instead of 10: the loss of a third training
# run of the shipped checkpoint (--init-from models/matchinformer-small.pt, 2026-12-24). Better on
# validation, worse closed loop, not shipped (docs/results.md, "The class term's weight, 30").
# The same network and schedule as matchinformer-small.yaml; not measured from scratch.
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
heading_decoupling: true
trajectory_loss: true
lambda_pos: 1.0
lambda_class: 3.0
# The class cross-entropy is a weighted mean here (docs/training.md), where the paper's eq. 8 sums it
# over all anchors against trajectory terms summed over the matched ones; at 1.0 the trajectory
# terms dominated every clipped step and the model stayed overconfident on duplicate anchors.
# 10 in the preset; 30 here, the next half-decade step toward the paper's implied factor (chosen
# before the run; docs/results.md, "The class term's weight, 30").
omega_class: 30.0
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
