#include "ecml/search/reliability.h"

#include <cmath>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"

namespace ecml::search {

double MapTexture(const Image& rgb) {
  if (rgb.height < 3 || rgb.width < 3 || rgb.channels < 1) return 0;
  auto grey = [&](int y, int x) {
    float s = 0;
    for (int c = 0; c < rgb.channels; ++c) s += rgb.data[rgb.Index(c, y, x)];
    return s / static_cast<float>(rgb.channels);
  };
  double sum = 0;
  for (int y = 1; y + 1 < rgb.height; ++y)
    for (int x = 1; x + 1 < rgb.width; ++x)
      sum += 0.5 * std::hypot(grey(y, x + 1) - grey(y, x - 1), grey(y + 1, x) - grey(y - 1, x));
  return sum / (static_cast<double>(rgb.height - 2) * static_cast<double>(rgb.width - 2));
}

int OccupiedPixels(const Image& bev) {
  int n = 0;
  for (int y = 0; y < bev.height; ++y)
    for (int x = 0; x < bev.width; ++x) n += bev.data[bev.Index(0, y, x)] > 0 ? 1 : 0;
  return n;
}

ReliabilityEvidence GatherReliabilityEvidence(const Posterior& posterior, double confidence, const Image& bev,
                                              double map_texture, double best_heading_deg, double prior_heading_deg,
                                              double heading_tolerance_deg) {
  ReliabilityEvidence e;
  e.confidence = confidence;
  const auto& h = posterior.hypotheses;  // sorted by probability
  if (h.size() >= 2 && h[0].probability > 0) e.rival_ratio = h[1].probability / h[0].probability;
  e.bev_pixels = OccupiedPixels(bev);
  e.map_texture = map_texture;
  e.heading_offset_deg = WrapDeg(best_heading_deg - prior_heading_deg);
  e.heading_tolerance_deg = heading_tolerance_deg;
  return e;
}

Reliability AssessReliability(const ReliabilityEvidence& e, const ReliabilityThresholds& t) {
  Reliability r;
  auto flag = [&r](bool when, const char* reason) {
    if (when) r.reasons.push_back(reason);
  };
  flag(e.confidence < t.min_confidence, "flat-posterior");
  flag(e.rival_ratio >= t.max_rival_ratio, "multi-modal");
  flag(e.bev_pixels < t.min_bev_pixels, "few-points");
  flag(e.map_texture < t.min_map_texture, "low-texture");
  // A range that covers the whole circle has no edge.
  flag(e.heading_tolerance_deg > 0 && e.heading_tolerance_deg < 180 &&
           std::abs(e.heading_offset_deg) >= e.heading_tolerance_deg - t.heading_edge_deg,
       "heading-at-edge");
  r.reliable = r.reasons.empty();
  return r;
}

void ValidateReliabilityThresholds(const ReliabilityThresholds& t) {
  if (!(t.min_confidence >= 0 && t.min_confidence <= 1)) Fail("reliability min_confidence ", t.min_confidence, ": must be in [0, 1]");
  if (!(t.max_rival_ratio > 0 && t.max_rival_ratio <= 1))
    Fail("reliability max_rival_ratio ", t.max_rival_ratio, ": must be in (0, 1]");
  if (t.min_bev_pixels < 0) Fail("reliability min_bev_pixels ", t.min_bev_pixels, ": must be >= 0");
  if (!(t.min_map_texture >= 0)) Fail("reliability min_map_texture ", t.min_map_texture, ": must be >= 0");
  if (!(t.heading_edge_deg >= 0)) Fail("reliability heading_edge_deg ", t.heading_edge_deg, ": must be >= 0");
}

}  // namespace ecml::search
