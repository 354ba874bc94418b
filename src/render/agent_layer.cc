#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>
#include <string>

#include "occplan/render/layers.h"
#include "occplan/render/style.h"

namespace occplan {
namespace {

constexpr int kTrailSteps = 10;  // One second of history at 10 Hz, like the observation window.

Color Darker(const Color& c, double amount) {
  return Lerp(c, Color{0.0, 0.0, 0.0, c.a}, amount);
}

std::string Capitalised(const char* name) {
  std::string s = name;
  if (!s.empty()) s[0] = static_cast<char>(s[0] - 'a' + 'A');
  return s;
}

}  // namespace

AgentLayer::AgentLayer(const Scene& scene, int step, const Observation* observation)
    : scene_(scene),
      step_(step),
      has_observation_(observation != nullptr),
      first_history_step_(observation ? observation->first_step : 0) {
  if (step < 0 || step >= scene.num_steps()) {
    throw std::out_of_range("AgentLayer: step " + std::to_string(step) +
                            " is outside the scene's " + std::to_string(scene.num_steps()) +
                            " steps");
  }
  const int n = static_cast<int>(scene.tracks().size());
  status_.assign(n, Status::kAbsent);
  occluder_.assign(n, false);
  std::set<int> hidden, observed;
  if (observation) {
    if (!observation->visible.empty() && static_cast<int>(observation->visible.size()) != n) {
      throw std::invalid_argument("AgentLayer: the observation has visibility for " +
                                  std::to_string(observation->visible.size()) +
                                  " tracks but the scene has " + std::to_string(n));
    }
    visible_ = observation->visible;
    for (const HiddenAgent& h : observation->hidden_agents) hidden.insert(h.track_index);
    observed.insert(observation->observed_agents.begin(), observation->observed_agents.end());
    for (int t : observation->occluding_tracks)
      if (t >= 0 && t < n) occluder_[t] = true;
    if (observation->focal_occluder >= 0 && observation->focal_occluder < n)
      occluder_[observation->focal_occluder] = true;
  }
  for (int i = 0; i < n; ++i) {
    if (!scene.track(i).states[step].valid) continue;
    if (i == scene.sdc_index()) {
      status_[i] = Status::kEgo;
    } else if (!observation || observed.count(i)) {
      status_[i] = Status::kObserved;
    } else if (hidden.count(i)) {
      status_[i] = Status::kHidden;
    } else {
      status_[i] = Status::kOutOfRange;
    }
  }
}

AgentLayer::Status AgentLayer::StatusOf(int index) const {
  if (index < 0 || index >= static_cast<int>(status_.size())) return Status::kAbsent;
  return status_[index];
}

std::vector<std::vector<Vec2>> AgentLayer::TrailOf(int index) const {
  std::vector<std::vector<Vec2>> runs(1);
  const Track& track = scene_.track(index);
  auto seen = [&](int s) {
    if (s < 0 || s >= scene_.num_steps() || !track.states[s].valid) return false;
    if (!has_observation_ || index == scene_.sdc_index()) return true;
    const int h = s - first_history_step_;
    if (visible_.empty() || h < 0 || h >= static_cast<int>(visible_[index].size())) return false;
    return visible_[index][h] != 0;
  };
  const int first = has_observation_ ? first_history_step_ : step_ - kTrailSteps;
  for (int s = std::max(0, first); s <= step_; ++s) {
    if (seen(s)) {
      runs.back().push_back(track.states[s].position());
    } else if (!runs.back().empty()) {
      runs.emplace_back();
    }
  }
  runs.erase(std::remove_if(runs.begin(), runs.end(), [](const auto& r) { return r.empty(); }),
             runs.end());
  return runs;
}

void AgentLayer::Draw(Painter& painter) const {
  const int n = static_cast<int>(status_.size());
  // Trails under every box.
  for (int i = 0; i < n; ++i) {
    if (status_[i] == Status::kAbsent || status_[i] == Status::kOutOfRange) continue;
    const Color base =
        i == scene_.sdc_index() ? palette::kEgo : palette::AgentColor(scene_.track(i).type);
    for (const auto& run : TrailOf(i)) {
      painter.Polyline(run, Stroke{base.WithAlpha(0.55), 2.0, LengthUnit::kPixels, {}, true});
      for (const Vec2& p : run)
        painter.Circle(p, 1.8, LengthUnit::kPixels, base.WithAlpha(0.8), std::nullopt);
    }
  }
  // Faint and hidden agents first, so observed ones stay on top where they touch.
  for (const Status pass :
       {Status::kOutOfRange, Status::kHidden, Status::kObserved, Status::kEgo}) {
    for (int i = 0; i < n; ++i) {
      if (status_[i] != pass) continue;
      const Track& track = scene_.track(i);
      const AgentState& state = track.states[step_];
      const OrientedBox box = state.box();
      const auto corners = box.Corners();
      const Color base = palette::AgentColor(track.type);
      switch (pass) {
        case Status::kOutOfRange:
          painter.Box(box, base.WithAlpha(0.18),
                      Stroke{base.WithAlpha(0.6), 1.0, LengthUnit::kPixels, {3.0, 3.0}});
          break;
        case Status::kHidden: {
          painter.Box(box, base.WithAlpha(0.55),
                      Stroke{Darker(base, 0.25), 2.0, LengthUnit::kPixels, {4.0, 3.0}});
          const double radius_m = 0.5 * std::hypot(state.length, state.width);
          const double ring_px = radius_m * painter.view().pixels_per_metre() + 6.0;
          painter.Circle(box.center, ring_px, LengthUnit::kPixels, std::nullopt,
                         Stroke{palette::kHidden, 2.0});
          const Vec2 c = painter.WorldToPixel(box.center);
          const ViewTransform& view = painter.view();
          painter.Text(view.PixelToWorld({c.x + ring_px * 0.72 + 3.0, c.y - ring_px * 0.72 - 3.0}),
                       "hidden",
                       TextStyle{12.0, palette::kHidden, true, TextAlign::kLeft, true,
                                 Color::Rgb(255, 255, 255, 0.9)});
          break;
        }
        case Status::kObserved:
          painter.Box(box, base, Stroke{palette::kAgentEdge, 1.0});
          painter.Polyline({corners[0], corners[1]},
                           Stroke{Darker(base, 0.55), 2.5, LengthUnit::kPixels});  // Front edge.
          break;
        case Status::kEgo: {
          painter.Box(box, palette::kEgo, Stroke{palette::kAgentEdge, 1.5});
          const Vec2 forward{std::cos(state.heading), std::sin(state.heading)};
          painter.Arrow(box.center, box.center + forward * (0.5 * state.length + 3.5),
                        Stroke{Color::Rgb(255, 255, 255), 4.5, LengthUnit::kPixels}, 13.0);
          painter.Arrow(box.center, box.center + forward * (0.5 * state.length + 3.0),
                        Stroke{Darker(palette::kEgo, 0.5), 2.5, LengthUnit::kPixels}, 10.0);
          break;
        }
        case Status::kAbsent:
          break;
      }
      if (occluder_[i] && pass != Status::kEgo)
        painter.Box(box, std::nullopt, Stroke{palette::kOccluderEdge, 2.8});
    }
  }
}

std::vector<LegendEntry> AgentLayer::Legend() const {
  std::vector<LegendEntry> entries;
  const int n = static_cast<int>(status_.size());
  auto any = [&](auto&& pred) {
    for (int i = 0; i < n; ++i)
      if (pred(i)) return true;
    return false;
  };
  if (any([&](int i) { return status_[i] == Status::kEgo; }))
    entries.push_back({"ego (heading arrow)",
                       LegendSymbol::kBox,
                       palette::kEgo,
                       Stroke{palette::kAgentEdge, 1.5},
                       {}});
  for (AgentType type :
       {AgentType::kVehicle, AgentType::kPedestrian, AgentType::kCyclist, AgentType::kOther}) {
    if (any([&](int i) {
          return status_[i] != Status::kAbsent && status_[i] != Status::kEgo &&
                 scene_.track(i).type == type;
        })) {
      entries.push_back({Capitalised(AgentTypeName(type)),
                         LegendSymbol::kBox,
                         palette::AgentColor(type),
                         Stroke{palette::kAgentEdge, 1.0},
                         {}});
    }
  }
  if (any([&](int i) { return occluder_[i] && status_[i] != Status::kAbsent; }))
    entries.push_back({"occluder (casts a shadow)",
                       LegendSymbol::kBox,
                       Color::Rgb(255, 255, 255),
                       Stroke{palette::kOccluderEdge, 2.5},
                       {}});
  if (any([&](int i) { return status_[i] == Status::kHidden; }))
    entries.push_back({"hidden agent (true position)",
                       LegendSymbol::kRing,
                       palette::kHidden,
                       Stroke{palette::kHidden, 2.0},
                       {}});
  if (any([&](int i) { return status_[i] == Status::kOutOfRange; }))
    entries.push_back(
        {"beyond sensor range",
         LegendSymbol::kBox,
         palette::kVehicle.WithAlpha(0.18),
         Stroke{palette::kVehicle.WithAlpha(0.6), 1.0, LengthUnit::kPixels, {3.0, 3.0}},
         {}});
  if (any([&](int i) {
        return status_[i] != Status::kAbsent && status_[i] != Status::kOutOfRange &&
               !TrailOf(i).empty() && TrailOf(i)[0].size() > 1;
      }))
    entries.push_back({has_observation_ ? "observed history (1 s)" : "history (1 s)",
                       LegendSymbol::kLine,
                       palette::kVehicle,
                       Stroke{palette::kVehicle.WithAlpha(0.55), 2.0},
                       {}});
  return entries;
}

}  // namespace occplan
