// ModelConfig: validation, YAML reading and writing (one field table drives all three).
#include "occplan/model/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace occplan::model {
namespace {

/// Shortest decimal text that reads back as exactly `value`.
std::string ShortestText(double value) {
  char buffer[64];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  std::string text = buffer;
  // YAML readers take "1e-05" as a number but "inf"/"nan" need YAML's own spelling.
  if (std::isinf(value)) text = value > 0 ? ".inf" : "-.inf";
  if (std::isnan(value)) text = ".nan";
  return text;
}

std::string Text(Variant v) {
  return VariantName(v);
}
std::string Text(std::int64_t v) {
  return std::to_string(v);
}
std::string Text(std::uint64_t v) {
  return std::to_string(v);
}
std::string Text(double v) {
  return ShortestText(v);
}
std::string Text(bool v) {
  return v ? "true" : "false";
}
template <typename T>
std::string Text(const std::vector<T>& values) {
  std::string out = "[";
  for (std::size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + Text(values[i]);
  return out + "]";
}

/// Calls f(name, t.field...) for every field of one or more TrainConfigs (const or not), in
/// file order.
template <typename F, typename... Train>
void VisitTrainFields(F&& f, Train&... t) {
  f("steps", t.steps...);
  f("batch_size", t.batch_size...);
  f("lr_peak", t.lr_peak...);
  f("warmup_steps", t.warmup_steps...);
  f("weight_decay", t.weight_decay...);
  f("grad_clip_norm", t.grad_clip_norm...);
  f("validation_interval", t.validation_interval...);
  f("checkpoint_interval", t.checkpoint_interval...);
  f("seed", t.seed...);
}

/// Calls f(name, c.field...) for every scalar or list field of one or more ModelConfigs, in file
/// order (`train` is visited separately).
template <typename F, typename... Config>
void VisitModelFields(F&& f, Config&... c) {
  f("variant", c.variant...);
  f("d_model", c.d_model...);
  f("heads", c.heads...);
  f("feedforward_width", c.feedforward_width...);
  f("encoder_layers", c.encoder_layers...);
  f("decoder_layers", c.decoder_layers...);
  f("dropout", c.dropout...);
  f("agent_mlp_hidden", c.agent_mlp_hidden...);
  f("polyline_point_widths", c.polyline_point_widths...);
  f("polyline_pooled_hidden", c.polyline_pooled_hidden...);
  f("anchor_mlp_hidden", c.anchor_mlp_hidden...);
  f("token_mlp_width", c.token_mlp_width...);
  f("token_mlp_hidden", c.token_mlp_hidden...);
  f("trajectory_head_hidden", c.trajectory_head_hidden...);
  f("mode_head_hidden", c.mode_head_hidden...);
  f("class_head_hidden", c.class_head_hidden...);
  f("position_head_hidden", c.position_head_hidden...);
  f("num_modes", c.num_modes...);
  f("heading_decoupling", c.heading_decoupling...);
  f("memory_position_encoding", c.memory_position_encoding...);
  f("trajectory_loss", c.trajectory_loss...);
  f("lambda_pos", c.lambda_pos...);
  f("lambda_class", c.lambda_class...);
  f("auxiliary_losses", c.auxiliary_losses...);
  f("omega_class", c.omega_class...);
  f("omega_pos", c.omega_pos...);
  f("omega_traj", c.omega_traj...);
  f("no_class_weight", c.no_class_weight...);
  f("sceneinformer_class_weights", c.sceneinformer_class_weights...);
}

/// The first broken rule: the field it concerns (dotted for train.*) and the full message.
struct ConfigError {
  std::string field;
  std::string message;
};

std::optional<ConfigError> FindConfigError(const ModelConfig& c) {
  std::optional<ConfigError> found;
  auto check = [&](const std::string& field, const auto& value, bool ok, const char* rule) {
    if (found || ok) return;
    found = ConfigError{field, "ModelConfig." + field + " = " + Text(value) + ": " + rule};
  };
  auto finite = [](double v) { return std::isfinite(v); };
  auto widths_ok = [](const std::vector<std::int64_t>& widths) {
    for (const std::int64_t w : widths) {
      if (w < 1 || w > 65536) return false;
    }
    return true;
  };
  constexpr const char* kWidthRule = "every width must be in [1, 65536]";
  check("d_model", c.d_model, c.d_model >= 1 && c.d_model <= 65536, "must be in [1, 65536]");
  check("heads", c.heads, c.heads >= 1 && c.heads <= c.d_model, "must be in [1, d_model]");
  check("heads", c.heads, c.heads >= 1 && c.d_model % c.heads == 0,
        ("must divide d_model = " + std::to_string(c.d_model)).c_str());
  check("feedforward_width", c.feedforward_width,
        c.feedforward_width >= 1 && c.feedforward_width <= 65536, "must be in [1, 65536]");
  check("encoder_layers", c.encoder_layers, c.encoder_layers >= 1 && c.encoder_layers <= 64,
        "must be in [1, 64]");
  check("decoder_layers", c.decoder_layers, c.decoder_layers >= 1 && c.decoder_layers <= 64,
        "must be in [1, 64]");
  check("dropout", c.dropout, finite(c.dropout) && c.dropout >= 0.0 && c.dropout < 1.0,
        "must be in [0, 1)");
  check("agent_mlp_hidden", c.agent_mlp_hidden, widths_ok(c.agent_mlp_hidden), kWidthRule);
  check("polyline_point_widths", c.polyline_point_widths,
        !c.polyline_point_widths.empty() && widths_ok(c.polyline_point_widths),
        "must be a non-empty list of widths in [1, 65536]");
  check("polyline_pooled_hidden", c.polyline_pooled_hidden, widths_ok(c.polyline_pooled_hidden),
        kWidthRule);
  check("anchor_mlp_hidden", c.anchor_mlp_hidden, widths_ok(c.anchor_mlp_hidden), kWidthRule);
  check("token_mlp_width", c.token_mlp_width, c.token_mlp_width >= 1 && c.token_mlp_width <= 65536,
        "must be in [1, 65536]");
  check("token_mlp_hidden", c.token_mlp_hidden, widths_ok(c.token_mlp_hidden), kWidthRule);
  check("trajectory_head_hidden", c.trajectory_head_hidden, widths_ok(c.trajectory_head_hidden),
        kWidthRule);
  check("mode_head_hidden", c.mode_head_hidden, widths_ok(c.mode_head_hidden), kWidthRule);
  check("class_head_hidden", c.class_head_hidden, widths_ok(c.class_head_hidden), kWidthRule);
  check("position_head_hidden", c.position_head_hidden, widths_ok(c.position_head_hidden),
        kWidthRule);
  check("num_modes", c.num_modes, c.num_modes >= 1 && c.num_modes <= 64, "must be in [1, 64]");
  check("lambda_pos", c.lambda_pos, finite(c.lambda_pos) && c.lambda_pos >= 0.0,
        "must be finite and >= 0");
  check("lambda_class", c.lambda_class, finite(c.lambda_class) && c.lambda_class >= 0.0,
        "must be finite and >= 0");
  check("omega_class", c.omega_class, finite(c.omega_class) && c.omega_class >= 0.0,
        "must be finite and >= 0");
  check("omega_pos", c.omega_pos, finite(c.omega_pos) && c.omega_pos >= 0.0,
        "must be finite and >= 0");
  check("omega_traj", c.omega_traj, finite(c.omega_traj) && c.omega_traj >= 0.0,
        "must be finite and >= 0");
  check("no_class_weight", c.no_class_weight,
        finite(c.no_class_weight) && c.no_class_weight > 0.0 && c.no_class_weight <= 1.0,
        "must be in (0, 1]");
  const auto& w = c.sceneinformer_class_weights;
  check("sceneinformer_class_weights", w,
        w.size() == 2 && finite(w[0]) && finite(w[1]) && w[0] > 0.0 && w[1] > 0.0,
        "must be two finite weights > 0 (free, occupied)");
  const TrainConfig& t = c.train;
  check("train.steps", t.steps, t.steps >= 1, "must be >= 1");
  check("train.batch_size", t.batch_size, t.batch_size >= 1 && t.batch_size <= 65536,
        "must be in [1, 65536]");
  check("train.lr_peak", t.lr_peak, finite(t.lr_peak) && t.lr_peak > 0.0, "must be finite and > 0");
  check("train.warmup_steps", t.warmup_steps, t.warmup_steps >= 0, "must be >= 0");
  check("train.weight_decay", t.weight_decay, finite(t.weight_decay) && t.weight_decay >= 0.0,
        "must be finite and >= 0");
  check("train.grad_clip_norm", t.grad_clip_norm,
        finite(t.grad_clip_norm) && t.grad_clip_norm >= 0.0,
        "must be finite and >= 0 (0 disables clipping)");
  check("train.validation_interval", t.validation_interval, t.validation_interval >= 1,
        "must be >= 1");
  check("train.checkpoint_interval", t.checkpoint_interval, t.checkpoint_interval >= 1,
        "must be >= 1");
  return found;
}

std::string NodeKind(const YAML::Node& node) {
  return node.IsMap() ? "mapping" : node.IsSequence() ? "sequence" : "null value";
}

/// Converts one scalar node to T; throws naming where, the field and the text.
template <typename T>
T ConvertScalar(const YAML::Node& node, const std::string& where, const std::string& field) {
  const char* expected = std::is_same_v<T, bool>            ? "true or false"
                         : std::is_same_v<T, double>        ? "a number"
                         : std::is_same_v<T, std::uint64_t> ? "a non-negative integer"
                                                            : "an integer";
  if (!node.IsScalar()) {
    throw std::invalid_argument(where + ": " + field + ": expected " + expected + ", got a " +
                                NodeKind(node));
  }
  const std::string& text = node.Scalar();
  // yaml-cpp reads "-1" as a huge uint64 and "1.5" as nothing: check the text ourselves.
  if constexpr (std::is_same_v<T, std::uint64_t>) {
    if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos) {
      throw std::invalid_argument(where + ": " + field + ": expected " + expected + ", got '" +
                                  text + "'");
    }
  }
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(where + ": " + field + ": expected " + expected + ", got '" + text +
                                "'");
  }
}

/// Reads `node` into `field`, whatever the field's type.
template <typename T>
void ReadField(const YAML::Node& node, const std::string& where, const std::string& field, T& out) {
  if constexpr (std::is_same_v<T, Variant>) {
    const std::string name = ConvertScalar<std::string>(node, where, field);
    try {
      out = ParseVariant(name);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(where + ": " + field + ": " + e.what());
    }
  } else if constexpr (std::is_same_v<T, std::vector<std::int64_t>> ||
                       std::is_same_v<T, std::vector<double>>) {
    using Element = typename T::value_type;
    if (!node.IsSequence()) {
      throw std::invalid_argument(
          where + ": " + field + ": expected a sequence like [64, 128], " + "got " +
          (node.IsScalar() ? "'" + node.Scalar() + "'" : "a " + NodeKind(node)));
    }
    T values;
    for (std::size_t i = 0; i < node.size(); ++i) {
      values.push_back(
          ConvertScalar<Element>(node[i], where, field + "[" + std::to_string(i) + "]"));
    }
    out = values;
  } else {
    out = ConvertScalar<T>(node, where, field);
  }
}

/// Known keys of one level, for the "unknown key" message.
template <typename Visit>
std::string KnownKeys(Visit visit) {
  std::string list;
  visit([&](const char* name, const auto&) {
    list += (list.empty() ? "" : ", ") + std::string(name);
  });
  return list;
}

/// Reads every key of `map` into the fields `visit` offers; records each field's line under
/// `prefix` + name; `nested` handles keys that open a nested mapping (returns false if unknown).
template <typename Visit, typename Nested>
void ReadMapping(const YAML::Node& map, const std::string& source, const std::string& prefix,
                 Visit visit, const std::string& known, Nested nested,
                 std::map<std::string, int>& line_of_field) {
  for (const auto& entry : map) {
    const int line = entry.first.Mark().line + 1;
    const std::string where = source + ":" + std::to_string(line);
    if (!entry.first.IsScalar()) throw std::invalid_argument(where + ": keys must be plain names");
    const std::string key = entry.first.Scalar();
    const std::string field = prefix + key;
    if (line_of_field.count(field)) {
      throw std::invalid_argument(where + ": repeated key '" + field + "' (first on line " +
                                  std::to_string(line_of_field[field]) + ")");
    }
    line_of_field[field] = line;
    bool handled = nested(key, entry.second, where);
    visit([&](const char* name, auto& value) {
      if (!handled && key == name) {
        ReadField(entry.second, where, field, value);
        handled = true;
      }
    });
    if (!handled) {
      throw std::invalid_argument(where + ": unknown key '" + field + "' (known keys: " + known +
                                  ")");
    }
  }
}

}  // namespace

std::string VariantName(Variant variant) {
  switch (variant) {
    case Variant::kMatchInformer:
      return "matchinformer";
    case Variant::kSceneInformer:
      return "sceneinformer";
  }
  throw std::invalid_argument("VariantName: unknown Variant value " +
                              std::to_string(static_cast<int>(variant)));
}

Variant ParseVariant(const std::string& name) {
  if (name == "matchinformer") return Variant::kMatchInformer;
  if (name == "sceneinformer") return Variant::kSceneInformer;
  throw std::invalid_argument("unknown model variant '" + name +
                              "' (known: matchinformer, sceneinformer)");
}

void CopyLossSettings(const ModelConfig& from, ModelConfig* to) {
  to->trajectory_loss = from.trajectory_loss;
  to->lambda_pos = from.lambda_pos;
  to->lambda_class = from.lambda_class;
  to->auxiliary_losses = from.auxiliary_losses;
  to->omega_class = from.omega_class;
  to->omega_pos = from.omega_pos;
  to->omega_traj = from.omega_traj;
  to->no_class_weight = from.no_class_weight;
  to->sceneinformer_class_weights = from.sceneinformer_class_weights;
}

void ValidateModelConfig(const ModelConfig& config) {
  if (const auto e = FindConfigError(config)) throw std::invalid_argument(e->message);
}

ModelConfig ParseModelConfigYaml(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(source_name + ":" + std::to_string(e.mark.line + 1) +
                                ": malformed YAML: " + e.msg);
  }
  ModelConfig config;
  std::map<std::string, int> line_of_field;
  if (!root.IsNull()) {
    auto model_fields = [&](auto&& f) { VisitModelFields(f, config); };
    auto train_fields = [&](auto&& f) { VisitTrainFields(f, config.train); };
    const std::string model_keys = KnownKeys(model_fields) + ", train";
    const std::string train_keys = KnownKeys(train_fields);
    if (!root.IsMap()) {
      throw std::invalid_argument(source_name + ": expected a mapping of model settings (known " +
                                  "keys: " + model_keys + ")");
    }
    auto no_nested = [](const std::string&, const YAML::Node&, const std::string&) {
      return false;
    };
    auto train_nested = [&](const std::string& key, const YAML::Node& value,
                            const std::string& where) {
      if (key != "train") return false;
      if (value.IsNull()) return true;
      if (!value.IsMap()) {
        throw std::invalid_argument(where +
                                    ": train: expected a mapping (known keys: " + train_keys + ")");
      }
      ReadMapping(value, source_name, "train.", train_fields, train_keys, no_nested, line_of_field);
      return true;
    };
    ReadMapping(root, source_name, "", model_fields, model_keys, train_nested, line_of_field);
  }
  if (const auto e = FindConfigError(config)) {
    const auto line = line_of_field.find(e->field);
    const std::string where = line == line_of_field.end()
                                  ? source_name
                                  : source_name + ":" + std::to_string(line->second);
    throw std::invalid_argument(where + ": " + e->message);
  }
  return config;
}

ModelConfig LoadModelConfigYaml(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot open the model configuration file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::invalid_argument(path + ": error while reading the file");
  // A file without a single setting is an emptied or truncated file, not a choice of the
  // defaults (a preset names at least its variant).
  bool has_setting = false;
  try {
    has_setting = !YAML::Load(text.str()).IsNull();
  } catch (const YAML::Exception&) {
    has_setting = true;  // ParseModelConfigYaml reports the syntax error with its line
  }
  if (!has_setting)
    throw std::invalid_argument(path + ": no model settings in the file (empty, or comments only)");
  return ParseModelConfigYaml(text.str(), path);
}

std::string ModelConfigToYaml(const ModelConfig& config) {
  std::ostringstream out;
  VisitModelFields(
      [&](const char* name, const auto& value) { out << name << ": " << Text(value) << "\n"; },
      config);
  out << "train:\n";
  VisitTrainFields([&](const char* name,
                       const auto& value) { out << "  " << name << ": " << Text(value) << "\n"; },
                   config.train);
  return out.str();
}

bool operator==(const TrainConfig& a, const TrainConfig& b) {
  bool equal = true;
  VisitTrainFields([&](const char*, const auto& x, const auto& y) { equal = equal && x == y; }, a,
                   b);
  return equal;
}

bool operator==(const ModelConfig& a, const ModelConfig& b) {
  bool equal = a.train == b.train;
  VisitModelFields([&](const char*, const auto& x, const auto& y) { equal = equal && x == y; }, a,
                   b);
  return equal;
}

}  // namespace occplan::model
