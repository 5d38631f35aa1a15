#include "ecml/eval/summary.h"

#include <algorithm>
#include <cmath>

namespace ecml::eval {

Stats ComputeStats(const std::vector<double>& values) {
  Stats s;
  if (values.empty()) return s;
  const double n = static_cast<double>(values.size());
  for (double v : values) s.mean += v / n;
  for (double v : values) s.std += (v - s.mean) * (v - s.mean) / n;
  s.std = std::sqrt(s.std);
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t h = sorted.size() / 2;
  s.median = sorted.size() % 2 ? sorted[h] : 0.5 * (sorted[h - 1] + sorted[h]);
  return s;
}

MethodSummary Summarize(const std::vector<WaypointResult>& results, int bins) {
  MethodSummary m;
  std::vector<double> px, ex, ey, deg, seconds;
  double random = 0, confidence = 0, pairs = 0, ssim = 0, psnr = 0;
  int within3 = 0, within5 = 0, within10 = 0, confident_within10 = 0, with_tiles = 0;
  int wrong_flagged = 0, good_flagged = 0;
  m.reliability.resize(static_cast<std::size_t>(std::max(1, bins)));
  for (std::size_t b = 0; b < m.reliability.size(); ++b) {
    m.reliability[b].lo = static_cast<double>(b) / m.reliability.size();
    m.reliability[b].hi = static_cast<double>(b + 1) / m.reliability.size();
  }
  for (const auto& r : results) {
    if (r.skipped) {
      ++m.skipped;
      continue;
    }
    px.push_back(r.error_px), ex.push_back(r.error_x_px), ey.push_back(r.error_y_px), deg.push_back(r.error_deg);
    seconds.push_back(r.seconds);
    random += r.random_error_px, confidence += r.confidence, pairs += static_cast<double>(r.pairs);
    within3 += r.error_px <= 3, within5 += r.error_px <= 5, within10 += r.error_px <= 10;
    if (r.confidence >= kConfidentAt) ++m.confident_count, confident_within10 += r.error_px <= 10;
    if (r.ssim >= -0.5) ++with_tiles, ssim += r.ssim, psnr += r.psnr_db;
    const auto b = std::min(m.reliability.size() - 1,
                            static_cast<std::size_t>(std::max(0.0, r.confidence) * m.reliability.size()));
    ReliabilityBin& bin = m.reliability[b];
    bin.mean_confidence += r.confidence;
    bin.within_10_px += r.error_px <= 10;
    ++bin.count;
    if (r.assessed) {
      ++m.assessed;
      if (r.error_px > 10) ++m.wrong, wrong_flagged += !r.reliable;
      else ++m.good, good_flagged += !r.reliable;
    }
  }
  if (m.wrong > 0) m.wrong_flagged = wrong_flagged / static_cast<double>(m.wrong);
  if (m.good > 0) m.good_flagged = good_flagged / static_cast<double>(m.good);
  for (auto& bin : m.reliability)
    if (bin.count > 0) bin.mean_confidence /= bin.count, bin.within_10_px /= bin.count;
  m.waypoints = static_cast<int>(px.size());
  if (m.waypoints == 0) return m;
  const double n = m.waypoints;
  m.error_px = ComputeStats(px), m.error_x_px = ComputeStats(ex), m.error_y_px = ComputeStats(ey);
  m.error_deg = ComputeStats(deg);
  m.within_3_px = within3 / n, m.within_5_px = within5 / n, m.within_10_px = within10 / n;
  m.random_error_px = random / n;
  m.mean_confidence = confidence / n;
  m.confident_within_10_px = m.confident_count > 0 ? confident_within10 / static_cast<double>(m.confident_count) : -1;
  const Stats t = ComputeStats(seconds);
  m.median_seconds = t.median, m.mean_seconds = t.mean;
  m.mean_pairs = pairs / n;
  if (with_tiles > 0) m.ssim = ssim / with_tiles, m.psnr_db = psnr / with_tiles;
  return m;
}

}  // namespace ecml::eval
