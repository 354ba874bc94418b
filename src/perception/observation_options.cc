// ObservationOptions: validation, YAML reading and writing.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "occplan/perception/observation.h"

namespace occplan {
namespace {

/// Most grid points the anchor grid may have before it is filtered (a spacing far below the
/// range would otherwise take unbounded time and memory).
constexpr double kMaxGridPoints = 4.0e6;

/// Shortest decimal text that reads back as exactly `value`.
std::string ShortestText(double value) {
  char buffer[64];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  return buffer;
}

/// The first broken rule: the field it concerns and the full message.
struct OptionError {
  std::string field;
  std::string message;
};

std::optional<OptionError> FindOptionError(const ObservationOptions& o) {
  auto error = [](const std::string& field, const std::string& value, const std::string& rule) {
    return OptionError{field, "ObservationOptions." + field + " = " + value + ": " + rule};
  };
  auto real = [&](const char* field, double value, bool ok,
                  const char* rule) -> std::optional<OptionError> {
    if (std::isfinite(value) && ok) return std::nullopt;
    return error(field, ShortestText(value), std::isfinite(value) ? rule : "must be finite");
  };
  if (auto e = real("occlusion_level", o.occlusion_level,
                    o.occlusion_level >= 0.0 && o.occlusion_level <= 1.0, "must be in [0, 1]")) {
    return e;
  }
  if (auto e = real("sensor_range_m", o.sensor_range_m, o.sensor_range_m > 0.0, "must be > 0")) {
    return e;
  }
  if (auto e = real("focal_occluder_radius_m", o.focal_occluder_radius_m,
                    o.focal_occluder_radius_m >= 0.0, "must be >= 0")) {
    return e;
  }
  if (o.history_steps < 1) {
    return error("history_steps", std::to_string(o.history_steps), "must be >= 1");
  }
  if (auto e = real("sensor_forward_offset_m", o.sensor_forward_offset_m, true, "")) return e;
  if (auto e =
          real("anchor_spacing_m", o.anchor_spacing_m, o.anchor_spacing_m > 0.0, "must be > 0")) {
    return e;
  }
  const double per_axis = 2.0 * std::floor(o.sensor_range_m / o.anchor_spacing_m) + 3.0;
  if (per_axis * per_axis > kMaxGridPoints) {
    return error("anchor_spacing_m", ShortestText(o.anchor_spacing_m),
                 "too small for sensor_range_m = " + ShortestText(o.sensor_range_m) +
                     " (the anchor grid would have more than " + ShortestText(kMaxGridPoints) +
                     " points)");
  }
  if (o.max_grid_anchors < 1) {
    return error("max_grid_anchors", std::to_string(o.max_grid_anchors), "must be >= 1");
  }
  return std::nullopt;
}

const char* const kFieldNames[] = {
    "occlusion_level",  "sensor_range_m",           "focal_occluder_radius_m",
    "history_steps",    "sensor_forward_offset_m",  "anchor_spacing_m",
    "max_grid_anchors", "static_obstacles_occlude", "anchors_inside_static_obstacles",
};

std::string KnownFields() {
  std::string list;
  for (const char* name : kFieldNames) list += std::string(list.empty() ? "" : ", ") + name;
  return list;
}

/// Converts a scalar node; throws naming where, which field and which text.
template <typename T>
T ConvertScalar(const YAML::Node& node, const std::string& where, const std::string& field,
                const char* expected) {
  if (!node.IsScalar()) {
    throw std::invalid_argument(where + ": " + field + ": expected " + expected + ", got a " +
                                (node.IsMap()        ? "mapping"
                                 : node.IsSequence() ? "sequence"
                                                     : "null value"));
  }
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw std::invalid_argument(where + ": " + field + ": expected " + expected + ", got '" +
                                node.Scalar() + "'");
  }
}

}  // namespace

void ValidateObservationOptions(const ObservationOptions& options) {
  if (const auto e = FindOptionError(options)) throw std::invalid_argument(e->message);
}

ObservationOptions ParseObservationOptionsYaml(const std::string& yaml_text,
                                               const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(source_name + ":" + std::to_string(e.mark.line + 1) +
                                ": malformed YAML: " + e.msg);
  }
  ObservationOptions options;
  if (root.IsNull()) {
    ValidateObservationOptions(options);
    return options;
  }
  if (!root.IsMap()) {
    throw std::invalid_argument(
        source_name + ": expected a mapping of observation options (known keys: " + KnownFields() +
        ")");
  }
  std::map<std::string, int> line_of_field;
  for (const auto& entry : root) {
    const int line = entry.first.Mark().line + 1;
    const std::string where = source_name + ":" + std::to_string(line);
    if (!entry.first.IsScalar()) throw std::invalid_argument(where + ": keys must be plain names");
    const std::string key = entry.first.Scalar();
    if (line_of_field.count(key)) {
      throw std::invalid_argument(where + ": repeated key '" + key + "' (first on line " +
                                  std::to_string(line_of_field[key]) + ")");
    }
    line_of_field[key] = line;
    const YAML::Node& value = entry.second;
    if (key == "occlusion_level") {
      options.occlusion_level = ConvertScalar<double>(value, where, key, "a number");
    } else if (key == "sensor_range_m") {
      options.sensor_range_m = ConvertScalar<double>(value, where, key, "a number");
    } else if (key == "focal_occluder_radius_m") {
      options.focal_occluder_radius_m = ConvertScalar<double>(value, where, key, "a number");
    } else if (key == "history_steps") {
      options.history_steps = ConvertScalar<int>(value, where, key, "an integer");
    } else if (key == "sensor_forward_offset_m") {
      options.sensor_forward_offset_m = ConvertScalar<double>(value, where, key, "a number");
    } else if (key == "anchor_spacing_m") {
      options.anchor_spacing_m = ConvertScalar<double>(value, where, key, "a number");
    } else if (key == "max_grid_anchors") {
      options.max_grid_anchors = ConvertScalar<int>(value, where, key, "an integer");
    } else if (key == "static_obstacles_occlude") {
      options.static_obstacles_occlude = ConvertScalar<bool>(value, where, key, "true or false");
    } else if (key == "anchors_inside_static_obstacles") {
      options.anchors_inside_static_obstacles =
          ConvertScalar<bool>(value, where, key, "true or false");
    } else {
      throw std::invalid_argument(where + ": unknown key '" + key +
                                  "' (known keys: " + KnownFields() + ")");
    }
  }
  if (const auto e = FindOptionError(options)) {
    const auto line = line_of_field.find(e->field);
    const std::string where = line == line_of_field.end()
                                  ? source_name
                                  : source_name + ":" + std::to_string(line->second);
    throw std::invalid_argument(where + ": " + e->message);
  }
  return options;
}

std::string ObservationOptionsToYaml(const ObservationOptions& o) {
  std::ostringstream out;
  out << "occlusion_level: " << ShortestText(o.occlusion_level) << "\n"
      << "sensor_range_m: " << ShortestText(o.sensor_range_m) << "\n"
      << "focal_occluder_radius_m: " << ShortestText(o.focal_occluder_radius_m) << "\n"
      << "history_steps: " << o.history_steps << "\n"
      << "sensor_forward_offset_m: " << ShortestText(o.sensor_forward_offset_m) << "\n"
      << "anchor_spacing_m: " << ShortestText(o.anchor_spacing_m) << "\n"
      << "max_grid_anchors: " << o.max_grid_anchors << "\n"
      << "static_obstacles_occlude: " << (o.static_obstacles_occlude ? "true" : "false") << "\n"
      << "anchors_inside_static_obstacles: "
      << (o.anchors_inside_static_obstacles ? "true" : "false") << "\n";
  return out.str();
}

}  // namespace occplan
