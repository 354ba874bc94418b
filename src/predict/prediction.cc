#include "occplan/predict/prediction.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

namespace occplan {

std::vector<int> Prediction::Positives(double threshold) const {
  std::vector<int> indices;
  for (int i = 0; i < static_cast<int>(anchors.size()); ++i)
    if (anchors[i].occupancy > threshold) indices.push_back(i);
  std::stable_sort(indices.begin(), indices.end(),
                   [&](int a, int b) { return anchors[a].occupancy > anchors[b].occupancy; });
  return indices;
}

namespace {

/// Millimetres are far below any prediction's accuracy; rounding keeps the file small.
double Millimetres(double metres) {
  return std::round(metres * 1000.0) / 1000.0;
}

nlohmann::json Point(const Vec2& p) {
  return nlohmann::json::array({Millimetres(p.x), Millimetres(p.y)});
}

}  // namespace

std::string PredictionToJson(const Prediction& prediction) {
  nlohmann::json anchors = nlohmann::json::array();
  for (const AnchorPrediction& a : prediction.anchors) {
    nlohmann::json j;
    j["anchor"] = Point(a.anchor);
    j["is_grid"] = a.is_grid;
    j["observation_index"] = a.observation_index;
    j["track_index"] = a.track_index;
    j["occupancy"] = a.occupancy;
    if (a.class_given_occupied) {
      j["class_given_occupied"] = {{"vehicle", (*a.class_given_occupied)[0]},
                                   {"pedestrian", (*a.class_given_occupied)[1]},
                                   {"cyclist", (*a.class_given_occupied)[2]}};
    } else {
      j["class_given_occupied"] = nullptr;
    }
    j["has_pose"] = a.has_pose;
    j["position"] = Point(a.position);
    j["heading"] = a.heading;
    nlohmann::json modes = nlohmann::json::array();
    for (const PredictedMode& m : a.modes) {
      nlohmann::json points = nlohmann::json::array();
      for (const Vec2& p : m.points) points.push_back(Point(p));
      modes.push_back({{"probability", m.probability}, {"points", points}});
    }
    j["modes"] = modes;
    anchors.push_back(j);
  }
  nlohmann::json root;
  root["model"] = prediction.model;
  root["scenario_id"] = prediction.scenario_id;
  root["current_step"] = prediction.current_step;
  root["step_duration_s"] = prediction.step_duration_s;
  root["frame"] = "scene";
  root["positives"] = prediction.Positives(0.5);
  root["anchors"] = anchors;
  return root.dump() + "\n";
}

}  // namespace occplan
