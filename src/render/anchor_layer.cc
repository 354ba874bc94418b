#include "occplan/render/layers.h"
#include "occplan/render/style.h"

namespace occplan {

AnchorLayer::AnchorLayer(const Observation& observation) : anchors_(observation.anchors) {
  is_label_.assign(anchors_.size(), false);
  for (const HiddenAgent& hidden : observation.hidden_agents) {
    if (hidden.label_anchor >= 0 && hidden.label_anchor < static_cast<int>(anchors_.size()))
      is_label_[hidden.label_anchor] = true;
  }
}

void AnchorLayer::Draw(Painter& painter) const {
  for (std::size_t k = 0; k < anchors_.size(); ++k) {
    if (anchors_[k].kind == AnchorKind::kGrid && !is_label_[k])
      painter.Circle(anchors_[k].position, 1.6, LengthUnit::kPixels, palette::kGridAnchor,
                     std::nullopt);
  }
  for (std::size_t k = 0; k < anchors_.size(); ++k) {
    if (anchors_[k].kind == AnchorKind::kObservedAgent && !is_label_[k])
      painter.Circle(anchors_[k].position, 7.0, LengthUnit::kPixels, std::nullopt,
                     Stroke{palette::kAgentAnchor, 1.6});
  }
  // Labels last, as crosses that leave the hidden agent under them visible.
  for (std::size_t k = 0; k < anchors_.size(); ++k) {
    if (!is_label_[k]) continue;
    const Vec2 c = painter.WorldToPixel(anchors_[k].position);
    const ViewTransform& view = painter.view();
    const double r = 4.5;
    for (const Stroke& stroke :
         {Stroke{Color::Rgb(255, 255, 255), 4.0}, Stroke{palette::kLabelAnchor, 2.0}}) {
      painter.Polyline(
          {view.PixelToWorld({c.x - r, c.y - r}), view.PixelToWorld({c.x + r, c.y + r})}, stroke);
      painter.Polyline(
          {view.PixelToWorld({c.x - r, c.y + r}), view.PixelToWorld({c.x + r, c.y - r})}, stroke);
    }
  }
}

std::vector<LegendEntry> AnchorLayer::Legend() const {
  bool grid = false, agent = false, label = false;
  for (std::size_t k = 0; k < anchors_.size(); ++k) {
    grid |= anchors_[k].kind == AnchorKind::kGrid && !is_label_[k];
    agent |= anchors_[k].kind == AnchorKind::kObservedAgent && !is_label_[k];
    label |= is_label_[k];
  }
  std::vector<LegendEntry> entries;
  if (grid)
    entries.push_back({"grid anchor (occluded area)",
                       LegendSymbol::kDot,
                       palette::kGridAnchor,
                       std::nullopt,
                       {}});
  if (agent)
    entries.push_back({"observed-agent anchor",
                       LegendSymbol::kRing,
                       palette::kAgentAnchor,
                       Stroke{palette::kAgentAnchor, 1.6},
                       {}});
  if (label)
    entries.push_back({"label anchor of a hidden agent",
                       LegendSymbol::kCross,
                       palette::kLabelAnchor,
                       Stroke{palette::kLabelAnchor, 2.0},
                       {}});
  return entries;
}

}  // namespace occplan
