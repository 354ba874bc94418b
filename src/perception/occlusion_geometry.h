// Exact bird's-eye occlusion geometry used by Observe and Observation::IsOccludedNow: segment
// tests against oriented boxes and polygons, bearing intervals seen from the sensor, a bearing
// bucket index that prunes occluder candidates, and shadow polygons. Internal to the module.
#pragma once

#include <cstdint>
#include <vector>

#include "occplan/scene/geometry.h"

namespace occplan::perception_internal {

/// True when the closed segment a→b touches the closed oriented box (slab clipping in the box
/// frame, Liang–Barsky). A segment ending inside the box touches it.
bool SegmentTouchesBox(const Vec2& a, const Vec2& b, const OrientedBox& box);
/// The same with the box heading's cosine and sine given (computed once per box).
bool SegmentTouchesBox(const Vec2& a, const Vec2& b, const OrientedBox& box, double cos_heading,
                       double sin_heading);

/// True when the closed segment a→b touches the closed polygon: it meets an edge, or b lies
/// inside (a is the sensor, never inside an occluder that is used).
bool SegmentTouchesPolygon(const Vec2& a, const Vec2& b, const std::vector<Vec2>& polygon);

/// One occluding shape at one step, prepared for queries from one sensor position.
struct Occluder {
  bool is_box = true;                          ///< Box (agent) or polygon (static obstacle).
  OrientedBox box;                             ///< The agent's box [m] when is_box.
  double box_cos = 1.0;                        ///< cos(box.heading), set by PrepareOccluder.
  double box_sin = 0.0;                        ///< sin(box.heading), set by PrepareOccluder.
  const std::vector<Vec2>* polygon = nullptr;  ///< The obstacle's vertices [m] otherwise.
  int track = -1;                              ///< Track index of the agent; -1 for an obstacle.
  int feature = -1;           ///< Map feature index of the obstacle; -1 for an agent.
  double bearing_low = 0.0;   ///< Smallest bearing of the shape [rad], unwrapped.
  double bearing_span = 0.0;  ///< Angular width of the shape [rad], in [0, 2 pi).
  double min_distance = 0.0;  ///< Lower bound of the shape's distance to the sensor [m].
};

/// Fills the bearing interval and distance bound of `occluder` as seen from `sensor`. Returns
/// false when the sensor lies inside (or on the boundary of) the shape: such a shape casts no
/// meaningful shadow and is not used.
bool PrepareOccluder(const Vec2& sensor, Occluder* occluder);

/// Whether the segment sensor→p touches the occluder's shape (exact test).
bool SegmentTouchesOccluder(const Vec2& sensor, const Vec2& p, const Occluder& occluder);

/// Occluders bucketed by bearing around one sensor position: a query at bearing b only visits
/// the occluders whose bearing interval contains b (padded by a tiny angle, so that pruning never
/// rejects a shape the exact test would accept).
class BearingIndex {
 public:
  /// `occluders` must outlive the index and must already be prepared for `sensor`.
  BearingIndex(const Vec2& sensor, const std::vector<Occluder>& occluders);

  /// Calls visit(i) for each occluder i that the segment sensor→p touches, skipping the
  /// occluder whose track is `skip_track`. Stops early when visit returns false.
  template <typename Visit>
  void ForEachTouching(const Vec2& p, int skip_track, Visit&& visit) const;

  /// Whether any occluder other than the one of `skip_track` touches the segment sensor→p.
  bool AnyTouching(const Vec2& p, int skip_track) const {
    bool any = false;
    ForEachTouching(p, skip_track, [&any](int) {
      any = true;
      return false;
    });
    return any;
  }

 private:
  int BucketOf(double bearing) const;
  bool InInterval(const Occluder& occluder, double bearing) const;

  Vec2 sensor_;
  const std::vector<Occluder>* occluders_;
  int num_buckets_ = 1;
  std::vector<int> bucket_start_;  ///< CSR offsets into bucket_items_, num_buckets_ + 1 entries.
  std::vector<int> bucket_items_;  ///< Occluder indices per bucket.
};

/// The shadow of a prepared occluder: its silhouette as seen from the sensor (the near boundary,
/// found per sub-interval between vertex bearings, so concave polygons are handled) extended
/// radially to `far_radius_m`, with the far boundary subdivided so that its chords stay outside
/// that radius. Counter-clockwise.
std::vector<Vec2> ShadowPolygon(const Vec2& sensor, const Occluder& occluder, double far_radius_m);

/// Uniform double in [0, 1) from the top 53 bits of a raw 64-bit draw (independent of the
/// standard library's distributions).
inline double UnitFromBits(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

// ---- template implementation ----

template <typename Visit>
void BearingIndex::ForEachTouching(const Vec2& p, int skip_track, Visit&& visit) const {
  const Vec2 d = p - sensor_;
  const double distance = std::sqrt(d.x * d.x + d.y * d.y);  // only prunes (padded bound)
  if (distance == 0.0) return;
  const double bearing = std::atan2(d.y, d.x);
  const int bucket = BucketOf(bearing);
  const std::vector<Occluder>& occluders = *occluders_;
  for (int k = bucket_start_[bucket]; k < bucket_start_[bucket + 1]; ++k) {
    const int i = bucket_items_[k];
    const Occluder& o = occluders[i];
    if (o.track >= 0 && o.track == skip_track) continue;
    if (o.min_distance > distance) continue;
    if (!InInterval(o, bearing)) continue;
    if (!SegmentTouchesOccluder(sensor_, p, o)) continue;
    if (!visit(i)) return;
  }
}

}  // namespace occplan::perception_internal
