#include "ecml/localize/report.h"

#include <cmath>
#include <sstream>

namespace ecml::localize {
using nlohmann::json;

json PoseJson(const search::PlacedPose& p) {
  json j;
  j["x_px"] = p.source_px.x;
  j["y_px"] = p.source_px.y;
  if (p.crs) {
    j["easting"] = p.crs->easting;
    j["northing"] = p.crs->northing;
  }
  if (p.lat_lon) {
    j["lat"] = p.lat_lon->lat;
    j["lon"] = p.lat_lon->lon;
  }
  j["heading_deg"] = p.heading_deg;
  return j;
}

json ToJson(const LocalizeReport& r) {
  json j = PoseJson(r.best);
  if (!r.crs.empty()) j["crs"] = r.crs;
  const search::Posterior& post = r.posterior;
  j["energy"] = r.energy;
  j["confidence"] = r.confidence;
  j["covariance_m2"] = {{post.covariance_m2[0], post.covariance_m2[1]}, {post.covariance_m2[2], post.covariance_m2[3]}};
  j["heading_std_deg"] = post.heading_std_deg;
  j["entropy"] = post.entropy;
  j["kept_mass"] = post.kept_mass;  // 1 unless a large map's search kept only its lowest energies
  j["hypotheses"] = json::array();
  for (const PlacedHypothesis& h : r.hypotheses) {
    json hj = PoseJson(h.pose);
    hj["energy"] = h.energy;
    hj["probability"] = h.probability;
    j["hypotheses"].push_back(hj);
  }
  j["pairs_scored"] = r.pairs_scored;
  j["seconds"] = r.seconds;
  j["temperature"] = post.temperature;
  if (r.error_m) j["error_m"] = *r.error_m;
  j["search"] = r.search;
  j["stages"] = json::array();
  for (const search::SearchStage& st : r.stages)
    j["stages"].push_back({{"name", st.name}, {"pairs", st.pairs}, {"seconds", st.seconds}});
  j["precision"] = r.precision;
  j["template_turn_deg"] = r.template_turn_deg;
  if (r.cascade)
    j["cascade"] = {{"proposals", r.cascade->proposals}, {"radius_px", r.cascade->radius_px},
                    {"radius_deg", r.cascade->radius_deg}, {"nms_px", r.cascade->nms_px},
                    {"coverage", r.cascade->coverage},   {"refine_confidence", r.cascade->refine_confidence},
                    {"proposal_models", r.cascade->proposal_models},
                    {"proposal_test_time_turns", r.cascade->proposal_test_time_turns},
                    {"proposal_pool_weight", r.cascade->proposal_pool_weight},
                    {"pose", r.cascade->pose},
                    {"proposal_mass", r.cascade->proposal_mass},
                    {"chosen_proposal", r.cascade->chosen_proposal}};
  j["ensemble_with"] = r.ensemble_with;
  j["test_time_turns"] = r.test_time_turns;
  j["test_time_mirror"] = r.test_time_mirror;
  j["searched_px"] = r.searched_px;
  j["reliable"] = r.reliability.reliable;
  j["reasons"] = r.reliability.reasons;
  const search::ReliabilityEvidence& e = r.evidence;
  j["reliability"] = {{"confidence", e.confidence}, {"rival_ratio", e.rival_ratio}, {"bev_pixels", e.bev_pixels},
                      {"map_texture", e.map_texture}, {"heading_offset_deg", e.heading_offset_deg}};
  return j;
}

std::string Summary(const std::string& scan, const std::string& map, const LocalizeReport& r) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(2);
  s << scan << " on " << map << "\n";
  s << "  position   x " << r.best.source_px.x << " px, y " << r.best.source_px.y << " px (map pixels)";
  if (r.best.crs) s << "  |  E " << r.best.crs->easting << "  N " << r.best.crs->northing << " (" << r.crs << ")";
  if (r.best.lat_lon) {
    s.precision(7);
    s << "  |  lat " << r.best.lat_lon->lat << "  lon " << r.best.lat_lon->lon;
    s.precision(2);
  }
  const search::Posterior& post = r.posterior;
  s << "\n  heading    " << r.best.heading_deg << " deg counter-clockwise from east, std " << post.heading_std_deg
    << " deg\n";
  s << "  confidence " << r.confidence << " (probability within 5 m and 3 deg); position std "
    << std::sqrt(post.covariance_m2[0]) << " m east, " << std::sqrt(post.covariance_m2[3]) << " m north; entropy "
    << post.entropy << " nats\n";
  s << "  reliable   " << (r.reliability.reliable ? "yes" : "NO, the fix may be wrong:");
  for (const std::string& reason : r.reliability.reasons) s << " " << reason;
  s << "\n  hypotheses";
  int n = 0;
  for (const PlacedHypothesis& h : r.hypotheses)
    s << (n++ ? ";" : "") << " " << h.probability << " at (" << h.pose.source_px.x << ", " << h.pose.source_px.y
      << ") px " << h.pose.heading_deg << " deg";
  s << "\n  searched   tile centres x " << r.searched_px[0] << " .. " << r.searched_px[2] << ", y " << r.searched_px[1]
    << " .. " << r.searched_px[3] << " px (the vehicle must lie within)";
  s << "\n  search     " << r.search << ", " << r.pairs_scored << " poses scored in " << r.seconds << " s, energy "
    << r.energy;
  if (r.stages.size() > 1) {
    s << " (";
    int k = 0;
    for (const search::SearchStage& st : r.stages)
      s << (k++ ? ", " : "") << st.name << " " << st.pairs << " in " << st.seconds << " s";
    s << ")";
  }
  s << "\n";
  if (!r.ensemble_with.empty() || r.test_time_turns > 1 || r.test_time_mirror)
    s << "  ensemble   " << r.ensemble_with.size() + 1 << " model(s) x " << r.test_time_turns * (r.test_time_mirror ? 2 : 1)
      << " view(s), energies pooled (temperature " << post.temperature << ")\n";
  if (r.error_m) s << "  error      " << *r.error_m << " m from the truth\n";
  return s.str();
}

}  // namespace ecml::localize
