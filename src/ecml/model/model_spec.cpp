#include "ecml/model/model_spec.h"

#include "ecml/core/enum_names.h"
#include "ecml/core/error.h"

namespace ecml {
template <>
struct EnumNames<model::ModelKind> {
  static const auto& Table() {
    using model::ModelKind;
    // The canonical architecture name of each kind (the CCTs also go by "cct-N" names).
    static const std::vector<std::pair<ModelKind, std::string>> table{
        {ModelKind::kCct, "ecml-ct"},        {ModelKind::kCnn, "ecml-cnn"}, {ModelKind::kClassifier, "classifier"},
        {ModelKind::kSiamese, "siamese"},    {ModelKind::kRsl, "rsl"}};
    return table;
  }
};
}  // namespace ecml

namespace ecml::model {

using nlohmann::json;

ModelKind KindOfArch(const std::string& arch, const std::string& source) {
  if (arch.rfind("cct-", 0) == 0) return ModelKind::kCct;
  std::string names;
  for (const auto& [kind, name] : EnumNames<ModelKind>::Table()) {
    if (name == arch) return kind;
    names += (names.empty() ? "" : ", ") + name + (kind == ModelKind::kCct ? ", cct-4, cct-7" : "");
  }
  Fail(source, ": unknown model architecture '", arch, "' (", names, ")");
}

json ToJson(const ModelSpec& s) {
  json j{{"arch", s.arch},
              {"arch_options", s.arch_options},
              {"tile_px", s.tile_px},
              {"mpp", s.mpp},
              {"bev_channels", s.bev_channels},
              {"height_reference", s.height_reference},
              {"min_height_m", s.min_height_m},
              {"mean", s.mean},
              {"stdev", s.stdev},
              {"temperature", s.temperature},
              {"info", s.info}};
  if (s.bev_px > 0) j["bev_px"] = s.bev_px;  // absent in the files of tile-sized BEVs, as before
  j["mount_height_m"] = s.mount_height_m;
  return j;
}

namespace {

template <typename T>
void Read(const json& j, const char* key, T& out, const std::string& source) {
  if (!j.contains(key)) return;  // missing fields keep their defaults (older files)
  try {
    out = j.at(key).get<T>();
  } catch (const json::exception& e) {
    Fail(source, ": field '", key, "' has the wrong type (", e.what(), ")");
  }
}

}  // namespace

ModelSpec ModelSpecFromJson(const json& j, const std::string& source) {
  if (!j.is_object()) Fail(source, ": model spec is not a JSON object");
  if (!j.contains("arch")) Fail(source, ": model spec has no 'arch'");
  ModelSpec s;
  Read(j, "arch", s.arch, source);
  Read(j, "arch_options", s.arch_options, source);
  Read(j, "tile_px", s.tile_px, source);
  Read(j, "bev_px", s.bev_px, source);
  Read(j, "mpp", s.mpp, source);
  Read(j, "bev_channels", s.bev_channels, source);
  Read(j, "height_reference", s.height_reference, source);
  Read(j, "min_height_m", s.min_height_m, source);
  Read(j, "mount_height_m", s.mount_height_m, source);
  Read(j, "mean", s.mean, source);
  Read(j, "stdev", s.stdev, source);
  Read(j, "temperature", s.temperature, source);
  Read(j, "info", s.info, source);
  if (s.arch_options.is_null()) s.arch_options = json::object();
  ValidateModelSpec(s, source);
  return s;
}

void ValidateModelSpec(const ModelSpec& s, const std::string& source) {
  const ModelKind kind = KindOfArch(s.arch, source);
  if (s.tile_px < 8) Fail(source, ": tile_px ", s.tile_px, " is too small (>= 8)");
  if (s.tile_px > kMaxTilePx) Fail(source, ": tile_px ", s.tile_px, " is larger than the limit of ", kMaxTilePx);
  if (s.bev_px != 0) {
    if (s.bev_px < s.tile_px || (s.bev_px - s.tile_px) % 2 != 0 || s.bev_px > kMaxTilePx)
      Fail(source, ": bev_px ", s.bev_px, " must be 0 or at least tile_px (", s.tile_px,
           "), by an even number of pixels, and at most ", kMaxTilePx);
    if (s.bev_px > s.tile_px && kind != ModelKind::kSiamese)
      Fail(source, ": bev_px ", s.bev_px, " is larger than tile_px ", s.tile_px,
           ", which only the siamese takes (a larger lidar template); ", s.arch, " scores tiles of one size");
  }
  if (!(s.mpp > 0)) Fail(source, ": mpp must be > 0, got ", s.mpp);
  if (s.bev_channels.empty()) Fail(source, ": bev_channels is empty");
  for (const auto& name : s.bev_channels) {
    try {
      bev::ParseBevChannel(name);
    } catch (const Error& e) {
      Fail(source, ": ", e.what());
    }
  }
  try {
    (void)bev::ParseHeightReference(s.height_reference);  // the one name table (bev/bev_names.cpp)
  } catch (const Error& e) {
    Fail(source, ": height_reference: ", e.what());
  }
  if (!(s.mount_height_m >= 0 && s.mount_height_m <= 10))
    Fail(source, ": mount_height_m must be within 0..10 m (0: the sensor frame), got ", s.mount_height_m);
  const size_t c = static_cast<size_t>(s.input_channels());
  if (s.mean.size() != s.stdev.size() || (!s.mean.empty() && s.mean.size() != c))
    Fail(source, ": mean/stdev must be empty or hold ", c, " values (lidar channels, R, G, B), got ",
         s.mean.size(), "/", s.stdev.size());
  for (float sd : s.stdev)
    if (!(sd > 0)) Fail(source, ": stdev values must be > 0, got ", sd);
  if (!(s.temperature > 0)) Fail(source, ": temperature must be > 0, got ", s.temperature);
  if (!s.arch_options.is_object()) Fail(source, ": arch_options must be a JSON object");
}

bev::BevOptions BevOptionsFor(const ModelSpec& s) {
  ValidateModelSpec(s);
  bev::BevOptions o;
  o.size_px = s.lidar_px();
  o.mpp = s.mpp;
  o.channels.clear();
  for (const auto& name : s.bev_channels) o.channels.push_back(bev::ParseBevChannel(name));
  o.height_reference = bev::ParseHeightReference(s.height_reference);
  o.min_height_m = s.min_height_m;
  if (s.mount_height_m > 0 && o.height_reference == bev::HeightReference::kSensor) {
    o.height_reference = bev::HeightReference::kGroundPlane;
    o.min_height_m = s.mount_height_m + s.min_height_m;
  }
  return o;
}

std::string NetworkDifference(const NetworkSpec& a, const NetworkSpec& b) {
  const std::pair<const char*, std::pair<std::string, std::string>> fields[] = {
      {"arch", {a.arch, b.arch}},
      {"arch_options", {a.arch_options.dump(), b.arch_options.dump()}},
      {"tile_px", {std::to_string(a.tile_px), std::to_string(b.tile_px)}},
      {"bev_px", {std::to_string(a.lidar_px()), std::to_string(b.lidar_px())}},
      {"mpp", {nlohmann::json(a.mpp).dump(), nlohmann::json(b.mpp).dump()}},
      {"bev_channels", {nlohmann::json(a.bev_channels).dump(), nlohmann::json(b.bev_channels).dump()}},
      {"height_reference", {a.height_reference, b.height_reference}},
      {"min_height_m", {nlohmann::json(a.min_height_m).dump(), nlohmann::json(b.min_height_m).dump()}},
  };
  for (const auto& [name, values] : fields)
    if (values.first != values.second) return std::string(name) + ": " + values.first + " vs " + values.second;
  return "";
}

}  // namespace ecml::model
