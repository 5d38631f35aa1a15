#include "ecml/protocol/protocol_spec.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "ecml/core/error.h"

namespace ecml::protocol {
namespace {

/// Reads one YAML mapping, refusing keys it was not asked for.
class Entry {
 public:
  Entry(const YAML::Node& node, std::string where) : node_(node), where_(std::move(where)) {
    if (!node_.IsMap()) Fail(where_, ": expected a mapping");
  }
  template <typename T>
  T Get(const std::string& key, const std::optional<T>& fallback = std::nullopt) {
    seen_.insert(key);
    const YAML::Node v = node_[key];
    if (!v) {
      if (fallback) return *fallback;
      Fail(where_, ": '", key, "' is missing");
    }
    try {
      return v.as<T>();
    } catch (const YAML::Exception&) {
      Fail(where_, ": '", key, "' has the wrong type");
    }
  }
  bool Has(const std::string& key) const { return static_cast<bool>(node_[key]); }
  YAML::Node Node(const std::string& key) {
    seen_.insert(key);
    return node_[key];
  }
  void Done() const {
    for (const auto& kv : node_) {
      const std::string key = kv.first.as<std::string>();
      if (!seen_.count(key)) Fail(where_, ": unknown key '", key, "'");
    }
  }
  const std::string& where() const { return where_; }

 private:
  YAML::Node node_;
  std::string where_;
  std::set<std::string> seen_;
};

std::string Expand(std::string text, const std::string& shared_dir) {
  const std::string token = "${shared}";
  for (std::size_t at; (at = text.find(token)) != std::string::npos;) text.replace(at, token.size(), shared_dir);
  return text;
}

Sensor ReadSensor(const YAML::Node& node, const std::string& where) {
  Entry e(node, where);
  Sensor s;
  s.beams = e.Get<int>("beams", s.beams);
  s.azimuth_step_deg = e.Get<double>("azimuth_step_deg", s.azimuth_step_deg);
  s.max_elevation_deg = e.Get<double>("max_elevation_deg", s.max_elevation_deg);
  s.min_elevation_deg = e.Get<double>("min_elevation_deg", s.min_elevation_deg);
  s.sensor_height_m = e.Get<double>("sensor_height_m", s.sensor_height_m);
  s.spacing_m = e.Get<double>("spacing_m", s.spacing_m);
  e.Done();
  if (s.beams < 1 || !(s.azimuth_step_deg > 0) || !(s.spacing_m > 0) || !(s.sensor_height_m > 0) ||
      !(s.max_elevation_deg > s.min_elevation_deg))
    Fail(where, ": needs beams >= 1, azimuth_step_deg, spacing_m and sensor_height_m > 0, max_elevation_deg > min_elevation_deg");
  return s;
}

Place ReadPlace(const std::string& name, const YAML::Node& node, const std::string& where, const std::string& shared) {
  Entry e(node, where);
  Place p;
  p.name = name;
  const int kinds = e.Has("raster") + e.Has("procedural") + e.Has("route");
  if (kinds != 1) Fail(where, ": give exactly one of 'raster' (with box_m), 'procedural' or 'route'");
  if (e.Has("route")) {
    p.kind = PlaceKind::kRoute;
    p.route = Expand(e.Get<std::string>("route"), shared);
    e.Done();
    return p;
  }
  if (e.Has("raster")) {
    p.kind = PlaceKind::kRasterCrop;
    p.raster = e.Get<std::string>("raster");
    const auto box = e.Get<std::vector<double>>("box_m");
    if (box.size() != 4) Fail(where, ": box_m must be [west, north, east, south] (4 numbers)");
    std::copy(box.begin(), box.end(), p.box_m.begin());
    if (!(p.box_m[0] >= 0 && p.box_m[1] >= 0 && p.box_m[2] > p.box_m[0] && p.box_m[3] > p.box_m[1]))
      Fail(where, ": box_m [west, north, east, south] needs 0 <= west < east and 0 <= north < south (metres from the NW corner)");
  } else {
    p.kind = PlaceKind::kProcedural;
    p.world_kind = e.Get<std::string>("procedural");
  }
  p.sensor = e.Get<std::string>("sensor");
  p.seed = e.Get<std::uint64_t>("seed");
  p.drives = e.Get<int>("drives");
  p.frames = e.Get<int>("frames");
  if (p.drives < 1 || p.frames < 1) Fail(where, ": drives and frames must be >= 1");
  e.Done();
  return p;
}

void Check(const ProtocolSpec& s) {
  const std::string& f = s.file;
  for (const auto& [name, p] : s.places) {
    if (p.kind == PlaceKind::kRasterCrop && !s.rasters.count(p.raster))
      Fail(f, ": place ", name, ": raster '", p.raster, "' is not in 'rasters'");
    if (p.kind != PlaceKind::kRoute && !s.sensors.count(p.sensor))
      Fail(f, ": place ", name, ": sensor '", p.sensor, "' is not in 'sensors'");
  }
  std::set<std::string> names;
  for (const Fold& fold : s.folds) {
    if (!names.insert(fold.name).second) Fail(f, ": two folds are named ", fold.name);
    const std::string where = f + ": fold " + fold.name;
    if (!s.places.count(fold.test)) Fail(where, ": test place '", fold.test, "' is not in 'places'");
    const Place& test = s.places.at(fold.test);
    for (const std::string& t : fold.train) {
      if (!s.places.count(t)) Fail(where, ": training place '", t, "' is not in 'places'");
      if (t == fold.test) Fail(where, ": trains on its own test place ", t);
      const Place& train = s.places.at(t);
      if (train.kind == PlaceKind::kRoute && test.kind == PlaceKind::kRoute && train.route == test.route)
        Fail(where, ": trains on its own test route ", t);
      if (test.kind == PlaceKind::kRasterCrop && train.kind == PlaceKind::kRasterCrop && train.raster == test.raster) {
        const double gap = BoxGapM(test.box_m, train.box_m);
        if (gap < s.min_gap_m)
          Fail(where, ": training place ", t, " lies ", gap, " m from test place ", fold.test, " (min_gap_m is ", s.min_gap_m, ")");
      }
      if (test.kind == PlaceKind::kProcedural && train.kind == PlaceKind::kProcedural &&
          train.world_kind == test.world_kind && train.seed == test.seed)
        Fail(where, ": training place ", t, " is the test place's world (", test.world_kind, ", seed ", test.seed, ")");
    }
    for (const std::string& a : fold.adapt) {
      if (!s.places.count(a)) Fail(where, ": adaptation place '", a, "' is not in 'places'");
      const Place& adapt = s.places.at(a);
      if (a == fold.test || (adapt.kind == PlaceKind::kRoute && adapt.route == test.route))
        Fail(where, ": adapts on its own test place ", a);
      if (adapt.kind != PlaceKind::kRoute && test.kind != PlaceKind::kRoute && adapt.seed == test.seed &&
          adapt.sensor == test.sensor)
        Fail(where, ": adaptation place ", a, " has the test place's seed and sensor: the same drives as the test");
    }
  }
  if (s.folds.empty()) Fail(f, ": no folds");
}

}  // namespace

const Place& ProtocolSpec::place(const std::string& n) const {
  const auto it = places.find(n);
  if (it == places.end()) Fail(file, ": no place named ", n);
  return it->second;
}

const Fold& ProtocolSpec::fold(const std::string& n) const {
  for (const Fold& f : folds)
    if (f.name == n) return f;
  std::string known;
  for (const Fold& f : folds) known += (known.empty() ? "" : ", ") + f.name;
  Fail(file, ": no fold named ", n, " (folds: ", known, ")");
}

std::string FoldRoleName(FoldRole role) { return role == FoldRole::kTest ? "test" : "validation"; }

double BoxGapM(const std::array<double, 4>& a, const std::array<double, 4>& b) {
  const double dx = std::max({0.0, b[0] - a[2], a[0] - b[2]});
  const double dy = std::max({0.0, b[1] - a[3], a[1] - b[3]});
  return std::hypot(dx, dy);
}

ProtocolSpec LoadProtocol(const std::string& path, const std::string& shared_dir) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    Fail("protocol ", path, ": cannot be read");
  } catch (const YAML::Exception& e) {
    Fail("protocol ", path, ": not valid YAML (", e.what(), ")");
  }
  ProtocolSpec s;
  s.file = path;
  Entry top(root, "protocol " + path);
  s.name = top.Get<std::string>("name");
  s.data_dir = Expand(top.Get<std::string>("data_dir", std::string("/tmp/ecml-protocol-data")), shared_dir);
  s.min_gap_m = top.Get<double>("min_gap_m", 200.0);
  if (YAML::Node ev = top.Node("evaluation")) {
    Entry e(ev, path + ": evaluation");
    s.evaluation.waypoints = e.Get<int>("waypoints", s.evaluation.waypoints);
    s.evaluation.map_px = e.Get<int>("map_px", s.evaluation.map_px);
    s.evaluation.heading_noise_deg = e.Get<double>("heading_noise_deg", s.evaluation.heading_noise_deg);
    s.evaluation.seed = e.Get<std::uint64_t>("seed", s.evaluation.seed);
    e.Done();
  }
  for (const auto& kv : top.Node("sensors"))
    s.sensors[kv.first.as<std::string>()] = ReadSensor(kv.second, path + ": sensors." + kv.first.as<std::string>());
  for (const auto& kv : top.Node("rasters")) s.rasters[kv.first.as<std::string>()] = Expand(kv.second.as<std::string>(), shared_dir);
  const YAML::Node places = top.Node("places");
  if (!places || !places.IsMap()) Fail(path, ": 'places' must be a mapping of place names");
  for (const auto& kv : places) {
    const std::string name = kv.first.as<std::string>();
    s.places[name] = ReadPlace(name, kv.second, path + ": places." + name, shared_dir);
  }
  const YAML::Node folds = top.Node("folds");
  if (!folds || !folds.IsSequence()) Fail(path, ": 'folds' must be a list");
  for (std::size_t i = 0; i < folds.size(); ++i) {
    Entry e(folds[i], path + ": folds[" + std::to_string(i) + "]");
    Fold fold;
    fold.name = e.Get<std::string>("name");
    const std::string role = e.Get<std::string>("role");
    if (role != "validation" && role != "test") Fail(e.where(), ": role must be validation or test, got ", role);
    fold.role = role == "test" ? FoldRole::kTest : FoldRole::kValidation;
    fold.land_use = e.Get<std::string>("land_use", std::string());
    fold.test = e.Get<std::string>("test");
    fold.train = e.Get<std::vector<std::string>>("train", std::vector<std::string>{});
    fold.adapt = e.Get<std::vector<std::string>>("adapt", std::vector<std::string>{});
    e.Done();
    s.folds.push_back(std::move(fold));
  }
  top.Done();
  eval::ValidateProtocol(s.evaluation);
  Check(s);
  return s;
}

}  // namespace ecml::protocol
