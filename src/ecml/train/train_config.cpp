#include "ecml/train/train_config.h"

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <set>
#include <type_traits>
#include <sstream>

#include "ecml/core/error.h"

namespace ecml::train {
namespace {

/// The offset of the first byte that is not part of a well-formed UTF-8 sequence, or npos.
std::size_t FirstInvalidUtf8(const std::string& text) {
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = s[i];
    std::size_t len = 1;
    unsigned int lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;  // no overlong forms
      if (c == 0xED) hi = 0x9F;  // no surrogates
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;
      if (c == 0xF4) hi = 0x8F;  // at most U+10FFFF
    } else {
      return i;
    }
    if (i + len > n || s[i + 1] < lo || s[i + 1] > hi) return i;
    for (std::size_t k = 2; k < len; ++k)
      if (s[i + k] < 0x80 || s[i + k] > 0xBF) return i;
    i += len;
  }
  return std::string::npos;
}

/// Calls visit(group, key, field) for every scalar or list field of the config: one list of
/// fields serves the YAML reader, the YAML writer and the JSON writer.
template <typename Config, typename Visitor>
void VisitFields(Config& c, Visitor&& v) {
  v("data", "frame_stride", c.data.frame_stride);
  v("data", "val_fraction", c.data.val_fraction);
  v("data", "max_val_frames", c.data.max_val_frames);
  v("data", "heading_noise_deg", c.data.heading_noise_deg);
  v("model", "arch", c.model.arch);
  v("model", "arch_options", c.model.arch_options);
  v("model", "tile_px", c.model.tile_px);
  v("model", "bev_px", c.model.bev_px);
  v("model", "mpp", c.model.mpp);
  v("model", "bev_channels", c.model.bev_channels);
  v("model", "height_reference", c.model.height_reference);
  v("model", "min_height_m", c.model.min_height_m);
  v("model", "mount_height_m", c.model.mount_height_m);
  v("model", "norm_frames", c.model.norm_frames);
  v("candidates", "dense_radius_px", c.candidates.dense_radius_px);
  v("candidates", "random", c.candidates.random);
  v("candidates", "random_min_distance_px", c.candidates.random_min_distance_px);
  v("candidates", "on_route", c.candidates.on_route);
  v("candidates", "mined", c.candidates.mined);
  v("candidates", "mine_every", c.candidates.mine_every);
  v("candidates", "mine_pool", c.candidates.mine_pool);
  v("candidates", "mine_separation_px", c.candidates.mine_separation_px);
  v("candidates", "mask_off_map", c.candidates.mask_off_map);
  v("augment", "rotate90", c.augment.rotate90);
  v("augment", "flip", c.augment.flip);
  v("augment", "brightness", c.augment.brightness);
  v("augment", "contrast", c.augment.contrast);
  v("augment", "saturation", c.augment.saturation);
  v("augment", "gamma", c.augment.gamma);
  v("augment", "channel_gain", c.augment.channel_gain);
  v("augment", "blur_px", c.augment.blur_px);
  v("augment", "noise", c.augment.noise);
  v("optim", "lr", c.optim.lr);
  v("optim", "weight_decay", c.optim.weight_decay);
  v("optim", "loss", c.optim.loss);
  v("optim", "batch_frames", c.optim.batch_frames);
  v("optim", "score_chunk", c.optim.score_chunk);
  v("optim", "graph_pairs", c.optim.graph_pairs);
  v("optim", "bf16", c.optim.bf16);
  v("optim", "lr_schedule", c.optim.lr_schedule);
  v("optim", "lr_min", c.optim.lr_min);
  v("optim", "ema_decay", c.optim.ema_decay);
  v("optim", "geometry_weight", c.optim.geometry_weight);
  v("schedule", "epochs", c.schedule.epochs);
  v("schedule", "steps", c.schedule.steps);
  v("schedule", "time_limit_min", c.schedule.time_limit_min);
  v("schedule", "checkpoint_every", c.schedule.checkpoint_every);
  v("schedule", "keep_checkpoints", c.schedule.keep_checkpoints);
  v("schedule", "log_every", c.schedule.log_every);
  v("schedule", "val_every", c.schedule.val_every);
  v("schedule", "seed", c.schedule.seed);
  v("schedule", "threads", c.schedule.threads);
  v("schedule", "device", c.schedule.device);
  v("validation", "map_px", c.validation.map_px);
  v("validation", "heading_noise_deg", c.validation.heading_noise_deg);
  v("validation", "search", c.validation.search);
  v("validation", "stride_px", c.validation.stride_px);
  v("validation", "stride_deg", c.validation.stride_deg);
  v("validation", "top_k", c.validation.top_k);
  v("validation", "frames", c.validation.frames);
  v("validation", "test_time_turns", c.validation.test_time_turns);
  v("validation", "test_time_mirror", c.validation.test_time_mirror);
  v("validation", "template_turn_deg", c.validation.template_turn_deg);
}

/// A YAML node as JSON: mappings, sequences and scalars (numbers, booleans and null as YAML
/// resolves them, the rest strings).
nlohmann::json JsonFromYaml(const YAML::Node& n) {
  if (n.IsMap()) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& kv : n) j[kv.first.as<std::string>()] = JsonFromYaml(kv.second);
    return j;
  }
  if (n.IsSequence()) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& v : n) j.push_back(JsonFromYaml(v));
    return j;
  }
  if (!n.IsScalar()) return nullptr;
  const std::string text = n.Scalar();
  if (n.Tag() != "!") {  // unquoted: YAML's own types
    bool b;
    std::int64_t i;
    double d;
    if (YAML::convert<std::int64_t>::decode(n, i)) return i;
    if (YAML::convert<double>::decode(n, d)) return d;
    if (YAML::convert<bool>::decode(n, b)) return b;
    if (text == "~" || text == "null") return nullptr;
  }
  return text;
}

/// An object-valued setting: a YAML mapping, or a JSON object written as a string (the form
/// configs used first, e.g. arch_options: '{"final_relu": false}').
nlohmann::json JsonObjectFromYaml(const YAML::Node& n, const std::string& what) {
  nlohmann::json j;
  if (n.IsNull()) {
    j = nlohmann::json::object();
  } else if (n.IsScalar()) {
    try {
      j = nlohmann::json::parse(n.Scalar());
    } catch (const nlohmann::json::exception& e) {
      Fail(what, ": neither a mapping nor a JSON object (", e.what(), ")");
    }
  } else {
    j = JsonFromYaml(n);
  }
  if (!j.is_object())
    Fail(what, ": must be a mapping of names to values, got ",
         j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  return j;
}

/// JSON as a YAML node (the inverse of JsonFromYaml).
YAML::Node YamlFromJson(const nlohmann::json& j) {
  YAML::Node n;
  if (j.is_object()) {
    n = YAML::Node(YAML::NodeType::Map);
    for (const auto& [k, v] : j.items()) n[k] = YamlFromJson(v);
  } else if (j.is_array()) {
    n = YAML::Node(YAML::NodeType::Sequence);
    for (const auto& v : j) n.push_back(YamlFromJson(v));
  } else if (j.is_boolean()) {
    n = j.get<bool>();
  } else if (j.is_number_integer()) {
    n = j.get<std::int64_t>();
  } else if (j.is_number()) {
    n = j.get<double>();
  } else if (j.is_string()) {
    n = j.get<std::string>();
  }
  return n;
}

struct Reader {
  const YAML::Node& root;
  const std::string& source;
  std::set<std::string>& seen;
  template <typename T>
  void operator()(const char* group, const char* key, T& field) {
    const YAML::Node g = root[group];
    if (!g) return;
    const YAML::Node n = g[key];
    if (!n) return;
    seen.insert(std::string(group) + "." + key);
    try {
      if constexpr (std::is_enum_v<T>)
        field = ParseName<T>(n.as<std::string>(), "config " + source + ": " + group + "." + key);
      else if constexpr (std::is_same_v<T, nlohmann::json>)
        field = JsonObjectFromYaml(n, "config " + source + ": " + group + "." + key);
      else
        field = n.as<T>();
    } catch (const YAML::Exception& e) {
      Fail("config ", source, ": ", group, ".", key, ": cannot read the value (", e.what(), ")");
    }
  }
};

/// A field as the YAML and JSON files hold it: enums by their name.
template <typename T>
auto AsWritten(const T& field) {
  if constexpr (std::is_enum_v<T>)
    return NameOf(field);
  else
    return field;
}

struct Writer {
  YAML::Node& root;
  template <typename T>
  void operator()(const char* group, const char* key, const T& field) {
    if constexpr (std::is_same_v<T, nlohmann::json>)
      root[group][key] = YamlFromJson(field);
    else
      root[group][key] = AsWritten(field);
  }
};

struct JsonWriter {
  nlohmann::json& root;
  template <typename T>
  void operator()(const char* group, const char* key, const T& field) {
    root[group][key] = AsWritten(field);
  }
};

TrainConfig ParseYamlTree(const std::string& yaml, const std::string& source, const TrainConfig& base) {
  TrainConfig config = base;
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::Exception& e) {
    Fail("config ", source, ": not valid YAML (", e.what(), ")");
  }
  if (root.IsNull()) return config;
  if (!root.IsMap()) Fail("config ", source, ": expected a mapping of groups (data, model, ...)");
  std::set<std::string> seen;
  VisitFields(config, Reader{root, source, seen});
  if (root["data"] && root["data"]["sources"]) {
    seen.insert("data.sources");
    if (!root["data"]["sources"].IsSequence())
      Fail("config ", source, ": data.sources must be a list of {drive, map} entries");
    config.data.sources.clear();
    for (const auto& s : root["data"]["sources"]) {
      if (!s["drive"] || !s["map"]) Fail("config ", source, ": data.sources entries need 'drive' and 'map'");
      config.data.sources.push_back({s["drive"].as<std::string>(), s["map"].as<std::string>()});
    }
  }
  if (root["out_dir"]) {
    seen.insert("out_dir");
    config.out_dir = root["out_dir"].as<std::string>();
  }
  // Unknown keys are errors: a misspelt hyper-parameter must not silently keep its default.
  for (const auto& g : root) {
    const std::string group = g.first.as<std::string>();
    if (group == "out_dir") continue;
    if (!g.second.IsMap()) Fail("config ", source, ": '", group, "' is not a group of settings");
    for (const auto& k : g.second) {
      const std::string name = group + "." + k.first.as<std::string>();
      if (!seen.count(name)) Fail("config ", source, ": unknown setting '", name, "'");
    }
  }
  return config;
}

}  // namespace

TrainConfig ParseTrainConfig(const std::string& yaml, const std::string& source, const TrainConfig& base) {
  // Settings are copied into JSON (the run's record, checkpoints), which holds UTF-8 only.
  if (const std::size_t bad = FirstInvalidUtf8(yaml); bad != std::string::npos)
    Fail("config ", source, ": not UTF-8 text (byte ", bad, ")");
  try {
    return ParseYamlTree(yaml, source, base);
  } catch (const YAML::Exception& e) {
    // A node of the wrong kind (a scalar where a group belongs, a list for a number, ...).
    Fail("config ", source, ": ", e.what());
  } catch (const nlohmann::json::exception& e) {
    Fail("config ", source, ": ", e.what());
  }
}

TrainConfig LoadTrainConfig(const std::string& path, const TrainConfig& base) {
  std::ifstream in(path);
  if (!in) Fail("config ", path, ": cannot open the file");
  std::stringstream text;
  text << in.rdbuf();
  return ParseTrainConfig(text.str(), path, base);
}

std::string TrainConfigToYaml(const TrainConfig& config) {
  YAML::Node root;
  TrainConfig copy = config;
  VisitFields(copy, Writer{root});
  for (const auto& s : config.data.sources) {
    YAML::Node n;
    n["drive"] = s.drive;
    n["map"] = s.map;
    root["data"]["sources"].push_back(n);
  }
  if (!config.out_dir.empty()) root["out_dir"] = config.out_dir;
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

nlohmann::json TrainConfigToJson(const TrainConfig& config) {
  nlohmann::json root;
  TrainConfig copy = config;
  VisitFields(copy, JsonWriter{root});
  root["data"]["sources"] = nlohmann::json::array();
  for (const auto& s : config.data.sources) root["data"]["sources"].push_back({{"drive", s.drive}, {"map", s.map}});
  root["out_dir"] = config.out_dir;
  return root;
}

void ValidateTrainConfig(const TrainConfig& c) {
  auto need = [](bool ok, const char* field, const std::string& what) {
    if (!ok) Fail("train config: ", field, " ", what);
  };
  need(c.data.frame_stride >= 1, "data.frame_stride", "must be >= 1");
  need(c.data.val_fraction >= 0 && c.data.val_fraction < 1, "data.val_fraction", "must be in [0, 1)");
  need(c.data.heading_noise_deg >= 0, "data.heading_noise_deg", "must be >= 0");
  model::ModelKind kind = model::ModelKind::kCct;
  try {
    kind = model::KindOfArch(c.model.arch, "`model.arch`");
  } catch (const Error& e) {
    Fail("train config: ", e.what());
  }
  need(c.model.arch_options.is_object(), "model.arch_options", "must be a mapping of option names to values");
  need(c.model.tile_px >= 8 && c.model.tile_px % 4 == 0 && c.model.tile_px <= kMaxTilePx, "model.tile_px",
       "must be a multiple of 4, >= 8 and <= " + std::to_string(kMaxTilePx));
  need(c.model.bev_px == 0 || (c.model.bev_px >= c.model.tile_px && (c.model.bev_px - c.model.tile_px) % 2 == 0 &&
                                c.model.bev_px <= kMaxTilePx),
       "model.bev_px",
       "must be 0 (the tile's size) or model.tile_px plus an even number of pixels, at most " +
           std::to_string(kMaxTilePx));
  need(c.model.bev_px <= c.model.tile_px || kind == model::ModelKind::kSiamese, "model.bev_px",
       "larger than model.tile_px needs model.arch siamese (a lidar template larger than the tile)");
  need(c.model.mpp > 0, "model.mpp", "must be > 0 metres per pixel");
  need(!c.model.bev_channels.empty(), "model.bev_channels", "must name at least one channel");
  try {
    (void)bev::ParseHeightReference(c.model.height_reference);  // the one name table (bev/bev_names.cpp)
  } catch (const Error& e) {
    need(false, "model.height_reference", e.what());
  }
  need(c.candidates.dense_radius_px >= 0, "candidates.dense_radius_px", "must be >= 0");
  need(c.candidates.random >= 0, "candidates.random", "must be >= 0");
  need(c.candidates.on_route >= 0, "candidates.on_route", "must be >= 0");
  need(c.candidates.mined >= 0, "candidates.mined", "must be >= 0");
  need(c.candidates.mine_every >= 1, "candidates.mine_every", "must be >= 1 step");
  need(c.candidates.mine_pool >= 1, "candidates.mine_pool", "must be >= 1 peak per frame");
  need(c.candidates.mine_separation_px >= 0, "candidates.mine_separation_px", "must be >= 0");
  need(c.candidates.mined == 0 || kind == model::ModelKind::kSiamese, "candidates.mined",
       "mines the model's own energy over whole maps, which needs a dense model: model.arch siamese");
  need(c.candidates.dense_radius_px > 0 || c.candidates.random + c.candidates.on_route + c.candidates.mined > 0,
       "candidates", "need at least two candidates");
  need(c.optim.lr > 0, "optim.lr", "must be > 0");
  need(c.optim.loss != Loss::kGeneratorL1 || kind == model::ModelKind::kRsl, "optim.loss",
       "'generator-l1' trains RSL's generator: it needs model.arch rsl");
  need(c.optim.lr_min >= 0 && c.optim.lr_min <= c.optim.lr, "optim.lr_min", "must be within 0..optim.lr");
  need(c.optim.ema_decay >= 0 && c.optim.ema_decay < 1, "optim.ema_decay", "must be in [0, 1) (0 = no average)");
  need(c.optim.batch_frames >= 1, "optim.batch_frames", "must be >= 1");
  need(c.optim.geometry_weight >= 0, "optim.geometry_weight", "must be >= 0 (0: no geometry loss)");
  need(c.optim.geometry_weight == 0 ||
           (kind == model::ModelKind::kSiamese && c.model.arch_options.contains("geometry_head") &&
            c.model.arch_options["geometry_head"] == 1),
       "optim.geometry_weight", "> 0 needs model.arch siamese with model.arch_options.geometry_head: 1");
  need(c.optim.score_chunk >= 1, "optim.score_chunk", "must be >= 1");
  need(c.optim.graph_pairs >= 0, "optim.graph_pairs", "must be >= 0 (0: always two passes)");
  need(c.schedule.epochs >= 1 || c.schedule.steps > 0, "schedule.epochs", "must be >= 1 (or set steps)");
  need(c.schedule.checkpoint_every >= 1, "schedule.checkpoint_every", "must be >= 1");
  need(c.schedule.keep_checkpoints >= 1, "schedule.keep_checkpoints", "must be >= 1");
  need(c.schedule.val_every >= 0, "schedule.val_every", "must be >= 0");
  need(c.schedule.log_every >= 1, "schedule.log_every", "must be >= 1");
  need(c.schedule.threads >= 1, "schedule.threads", "must be >= 1");
  need(c.augment.gamma >= 0 && c.augment.channel_gain >= 0 && c.augment.channel_gain < 1 && c.augment.blur_px >= 0 &&
           c.augment.noise >= 0,
       "augment", "gamma, blur_px and noise must be >= 0, channel_gain within 0..1");
  need(c.validation.map_px >= c.model.tile_px, "validation.map_px", "must be >= model.tile_px");
  need(c.validation.test_time_turns == 1 || c.validation.test_time_turns == 2 || c.validation.test_time_turns == 4,
       "validation.test_time_turns", "must be 1, 2 or 4");
  need(c.validation.template_turn_deg >= 0 && c.validation.template_turn_deg <= kMaxTemplateTurnDeg,
       "validation.template_turn_deg", "must be between 0 (off) and " + std::to_string(static_cast<int>(kMaxTemplateTurnDeg)) + " degrees");
  need(c.validation.stride_px >= 1 && c.validation.stride_deg >= 1 && c.validation.top_k >= 1, "validation",
       "stride_px, stride_deg and top_k must be >= 1");
}

model::ModelSpec SpecFromConfig(const TrainConfig& config) {
  model::ModelSpec spec;
  static_cast<model::NetworkSpec&>(spec) = config.model;  // the network and input; nothing fitted yet
  if (spec.bev_px == spec.tile_px) spec.bev_px = 0;
  model::ValidateModelSpec(spec, "train config");
  return spec;
}

}  // namespace ecml::train
