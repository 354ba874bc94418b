#include "occplan/model/batch.h"

namespace occplan::model {

SceneBatch SceneBatch::To(const torch::Device& device) const {
  SceneBatch out;
  out.agent_features = agent_features.to(device);
  out.agent_type = agent_type.to(device);
  out.agent_mask = agent_mask.to(device);
  out.map_features = map_features.to(device);
  out.map_point_mask = map_point_mask.to(device);
  out.map_mask = map_mask.to(device);
  out.anchors = anchors.to(device);
  out.anchor_mask = anchor_mask.to(device);
  out.anchor_is_grid = anchor_is_grid.to(device);
  return out;
}

TargetBatch TargetBatch::To(const torch::Device& device) const {
  TargetBatch out;
  out.gt_position = gt_position.to(device);
  out.gt_heading = gt_heading.to(device);
  out.gt_class = gt_class.to(device);
  out.gt_future = gt_future.to(device);
  out.gt_future_valid = gt_future_valid.to(device);
  out.gt_mask = gt_mask.to(device);
  out.gt_hidden = gt_hidden.to(device);
  out.gt_label_anchor = gt_label_anchor.to(device);
  return out;
}

torch::Tensor OccupancyFromClassProbabilities(const torch::Tensor& probabilities) {
  const std::int64_t classes = probabilities.size(-1);
  if (classes == 2) return probabilities.select(-1, 1);
  return 1.0 - probabilities.select(-1, classes - 1);
}

torch::Tensor ModelOutput::OccupancyProbability() const {
  return OccupancyFromClassProbabilities(torch::softmax(class_logits, -1));
}

}  // namespace occplan::model
