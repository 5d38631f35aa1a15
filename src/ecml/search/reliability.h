#pragma once
/// A localizer that knows when it is lost: a fix is flagged unreliable, with its reasons, when
///   - flat-posterior:  its confidence (posterior mass near the best pose) is low;
///   - multi-modal:     a separate hypothesis holds a similar share of the probability;
///   - few-points:      the BEV at the best heading has few occupied pixels (few points above the
///                      height threshold: nothing to match);
///   - low-texture:     the searched map has too little texture to tell places apart;
///   - heading-at-edge: the best heading lies at the edge of the searched heading range (the truth
///                      may lie outside it).
/// An unreliable fix is still an answer; `ecml localize --require-reliable` makes it an exit status.
#include <string>
#include <vector>

#include "ecml/core/image.h"
#include "ecml/search/posterior.h"

namespace ecml::search {

/// The thresholds; the defaults were chosen on validation drives of the training places (not on
/// the held-out test places) with the shipped siamese: scripts/calibrate_reliability.sh, where
/// confidence 0.3 and rival ratio 0.3 flagged 24 of 26 wrong fixes (> 10 px) and 19 of 94 good
/// ones, against 23 and 25 for 0.5 and 0.5. Figures in docs/robustness.md.
struct ReliabilityThresholds {
  double min_confidence = 0.3;    ///< flat-posterior below this confidence
  double max_rival_ratio = 0.3;   ///< multi-modal from this ratio of the second hypothesis' probability to the first's
  int min_bev_pixels = 60;        ///< few-points below this many occupied BEV pixels
  double min_map_texture = 0.01;  ///< low-texture below this mean grey gradient (0..1 per pixel)
  double heading_edge_deg = 0.5;  ///< heading-at-edge within this of the searched range's edge
};

/// What the assessment looks at, kept in reports so the thresholds can be calibrated.
struct ReliabilityEvidence {
  double confidence = 0;
  double rival_ratio = 0;           ///< second hypothesis' probability / the first's (0 with one mode)
  int bev_pixels = 0;               ///< occupied pixels of the BEV at the best heading
  double map_texture = 0;           ///< MapTexture of the searched map
  double heading_offset_deg = 0;    ///< best heading - prior, wrapped to [-180, 180)
  double heading_tolerance_deg = 0; ///< half-width of the searched heading range
};

struct Reliability {
  bool reliable = true;
  std::vector<std::string> reasons;  ///< the names above, in that order; empty when reliable
};

/// Mean absolute grey-level gradient (central differences, grey = mean of the channels) of `rgb`:
/// about 0 for a flat image, 0.02-0.1 for aerial imagery of built-up places.
double MapTexture(const Image& rgb);

/// Pixels of `bev` whose first channel (occupancy) is positive.
int OccupiedPixels(const Image& bev);

/// The evidence of one fix: its posterior and confidence, the BEV at the best heading, the
/// searched map and the heading prior it searched around.
ReliabilityEvidence GatherReliabilityEvidence(const Posterior& posterior, double confidence, const Image& bev,
                                              double map_texture, double best_heading_deg, double prior_heading_deg,
                                              double heading_tolerance_deg);

Reliability AssessReliability(const ReliabilityEvidence& evidence, const ReliabilityThresholds& thresholds = {});

/// Throws ecml::Error naming the field when a threshold is out of range.
void ValidateReliabilityThresholds(const ReliabilityThresholds& thresholds);

}  // namespace ecml::search
