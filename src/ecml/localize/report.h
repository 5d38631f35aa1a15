#pragma once
/// What `ecml localize` answers for one frame (Localizer::Run), as one typed struct: the JSON
/// contract (docs/output-json.md) and the readable summary are both written from it.
#include <cstddef>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ecml/search/cascade.h"
#include "ecml/search/placed_pose.h"
#include "ecml/search/posterior.h"
#include "ecml/search/reliability.h"

namespace ecml::localize {

struct PlacedHypothesis {
  search::PlacedPose pose;
  float energy = 0;
  double probability = 0;
};

/// The cascade's settings and how much of the proposal posterior it refined.
struct CascadeReport {
  int proposals = 0, radius_px = 0, radius_deg = 0, nms_px = 0;
  double coverage = 1;           ///< proposal posterior mass on the refined poses
  double refine_confidence = 0;  ///< the scorer's confidence times the coverage
  std::vector<std::string> proposal_models;  ///< the dense models whose pooled energy proposed
  int proposal_test_time_turns = 1;          ///< views of each proposal model
  double proposal_pool_weight = 0;           ///< the proposal energy's weight in the refined energies
  std::string pose = "refined";              ///< search::CascadePoseName of the answer's rule
  std::vector<double> proposal_mass;         ///< the refined posterior's mass on each proposal, best first
  std::size_t chosen_proposal = 0;           ///< the proposal with the most of it
};

struct LocalizeReport {
  search::PlacedPose best;
  std::string crs;  ///< the map's CRS name; empty without georeference
  float energy = 0;
  double confidence = 0;
  search::Posterior posterior;  ///< covariance, heading std, entropy, temperature
  std::vector<PlacedHypothesis> hypotheses;
  std::size_t pairs_scored = 0;
  double seconds = 0;
  std::string search;  ///< cascade | two-stage | exhaustive
  std::vector<search::SearchStage> stages;
  std::string precision;  ///< bf16 | fp32
  double template_turn_deg = 0.0;  ///< dense models' template turn (0: each heading through the lidar tower)
  std::optional<CascadeReport> cascade;
  std::vector<std::string> ensemble_with;  ///< models pooled with the scorer's; empty: one model
  int test_time_turns = 1;
  bool test_time_mirror = false;
  search::Reliability reliability;
  search::ReliabilityEvidence evidence;
  std::optional<double> error_m;  ///< with a truth
  /// The box of the tile centres searched, MAP's own pixels: x0, y0, x1, y1 (half a tile in from
  /// the map's border, or the region of interest); a vehicle outside it cannot be found.
  std::array<double, 4> searched_px{0, 0, 0, 0};
};

/// A pose's fields of the JSON contract: x_px, y_px (source raster), easting, northing, lat, lon, heading_deg.
nlohmann::json PoseJson(const search::PlacedPose& pose);

/// The JSON object of the contract table (docs/output-json.md).
nlohmann::json ToJson(const LocalizeReport& report);

/// The readable summary of `scan` on `map`.
std::string Summary(const std::string& scan, const std::string& map, const LocalizeReport& report);

}  // namespace ecml::localize
