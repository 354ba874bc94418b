// PlannerConfig: the YAML reader and writer. Each options struct is described once, as a table
// of its fields bound to an instance; the same table reads, writes and names the keys.
#include "occplan/planners/planner_config.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "occplan/scene/scene.h"

namespace occplan::planners {
namespace {

/// Shortest decimal text that reads back as exactly `value`.
std::string ShortestText(double value) {
  if (std::isinf(value)) return value > 0 ? ".inf" : "-.inf";
  char buffer[64];
  if (value == std::floor(value) && std::fabs(value) < 1e15) {
    std::snprintf(buffer, sizeof(buffer), "%.0f", value);  // 50, not 5e+01.
    return buffer;
  }
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof(buffer), "%.*g", precision, value);
    if (std::strtod(buffer, nullptr) == value) break;
  }
  return buffer;
}

/// A YAML scalar as a double quoted string (for text values such as Ipopt option values).
std::string Quoted(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

double ParseReal(const std::string& text, const std::string& where) {
  if (text == ".inf" || text == "+.inf") return std::numeric_limits<double>::infinity();
  if (text == "-.inf") return -std::numeric_limits<double>::infinity();
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || std::isnan(value))
    throw std::invalid_argument(where + ": expected a number, got '" + text + "'");
  return value;
}

long long ParseInteger(const std::string& text, const std::string& where, long long lo,
                       long long hi) {
  char* end = nullptr;
  errno = 0;
  const long long value = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE)
    throw std::invalid_argument(where + ": expected an integer, got '" + text + "'");
  if (value < lo || value > hi)
    throw std::invalid_argument(where + ": " + text + " is out of range [" + std::to_string(lo) +
                                ", " + std::to_string(hi) + "]");
  return value;
}

/// A mapping of fields and sub-sections bound to one options instance.
class Section {
 public:
  /// Reads one key's value node; `where` is "FILE:LINE: path.key".
  using Reader = std::function<void(const YAML::Node& value, const std::string& where)>;
  /// The value's YAML text (one line).
  using Writer = std::function<std::string()>;

  explicit Section(std::string path) : path_(std::move(path)) {}

  void Real(const char* name, double* target) {
    Scalar(name, [target](const std::string& text, const std::string& where) {
      *target = ParseReal(text, where);
    }, [target] { return ShortestText(*target); });
  }
  void Integer(const char* name, int* target) {
    Scalar(name, [target](const std::string& text, const std::string& where) {
      *target = static_cast<int>(ParseInteger(text, where, std::numeric_limits<int>::min(),
                                              std::numeric_limits<int>::max()));
    }, [target] { return std::to_string(*target); });
  }
  void Integer64(const char* name, std::int64_t* target) {
    Scalar(name, [target](const std::string& text, const std::string& where) {
      *target = ParseInteger(text, where, std::numeric_limits<std::int64_t>::min(),
                             std::numeric_limits<std::int64_t>::max());
    }, [target] { return std::to_string(*target); });
  }
  void Unsigned32(const char* name, std::uint32_t* target) {
    Scalar(name, [target](const std::string& text, const std::string& where) {
      *target = static_cast<std::uint32_t>(
          ParseInteger(text, where, 0, std::numeric_limits<std::uint32_t>::max()));
    }, [target] { return std::to_string(*target); });
  }
  void Flag(const char* name, bool* target) {
    Scalar(name, [target](const std::string& text, const std::string& where) {
      if (text != "true" && text != "false")
        throw std::invalid_argument(where + ": expected true or false, got '" + text + "'");
      *target = text == "true";
    }, [target] { return std::string(*target ? "true" : "false"); });
  }
  void Text(const char* name, std::string* target) {
    Scalar(name, [target](const std::string& text, const std::string&) { *target = text; },
           [target] { return Quoted(*target); });
  }
  /// A scalar field with its own conversion from and to text.
  void Scalar(const char* name, std::function<void(const std::string&, const std::string&)> parse,
              Writer write) {
    Field field;
    field.name = name;
    field.read = [parse = std::move(parse)](const YAML::Node& value, const std::string& where) {
      if (!value.IsScalar())
        throw std::invalid_argument(where + ": expected a single value, got a " +
                                    (value.IsMap()        ? "mapping"
                                     : value.IsSequence() ? "sequence"
                                                          : "null value"));
      parse(value.Scalar(), where);
    };
    field.write = std::move(write);
    fields_.push_back(std::move(field));
  }
  /// A field whose value is a mapping read and written by the caller (`write` gives the lines
  /// of the mapping without indentation, or "{}" for an empty one).
  void Mapping(const char* name, Reader read, Writer write) {
    Field field;
    field.name = name;
    field.read = std::move(read);
    field.write = std::move(write);
    field.mapping = true;
    fields_.push_back(std::move(field));
  }
  Section& Child(const char* name) {
    children_.emplace_back(name, std::make_unique<Section>(Join(name)));
    return *children_.back().second;
  }

  /// Reads `node` (a mapping, or null for "all defaults"). `lines` receives the line of every
  /// key read, by its full path ("planner.sampler.step_s").
  void Read(const YAML::Node& node, const std::string& source,
            std::map<std::string, int>* lines) const {
    if (node.IsNull()) return;
    const std::string at = source + ":" + std::to_string(node.Mark().line + 1) + ": ";
    if (!node.IsMap())
      throw std::invalid_argument(at + (path_.empty() ? "the file" : path_) +
                                  ": expected a mapping (known keys: " + KnownKeys() + ")");
    std::map<std::string, int> seen;
    for (const auto& entry : node) {
      const int line = entry.first.Mark().line + 1;
      const std::string here = source + ":" + std::to_string(line) + ": ";
      if (!entry.first.IsScalar())
        throw std::invalid_argument(here + (path_.empty() ? "" : path_ + ": ") +
                                    "keys must be plain names");
      const std::string key = entry.first.Scalar();
      if (seen.count(key))
        throw std::invalid_argument(here + Join(key) + ": repeated key (first on line " +
                                    std::to_string(seen[key]) + ")");
      seen[key] = line;
      (*lines)[Join(key)] = line;
      bool known = false;
      for (const Field& field : fields_) {
        if (field.name != key) continue;
        field.read(entry.second, here + Join(key));
        known = true;
      }
      for (const auto& [name, child] : children_) {
        if (name != key) continue;
        child->Read(entry.second, source, lines);
        known = true;
      }
      if (!known)
        throw std::invalid_argument(here + (path_.empty() ? "" : path_ + ": ") + "unknown key '" +
                                    key + "' (known keys: " + KnownKeys() + ")");
    }
  }

  void Write(std::ostream& out, int indent) const {
    const std::string pad(indent, ' ');
    for (const Field& field : fields_) {
      const std::string text = field.write();
      if (!field.mapping || text == "{}") {
        out << pad << field.name << ": " << text << "\n";
        continue;
      }
      out << pad << field.name << ":\n";
      std::istringstream lines(text);
      for (std::string line; std::getline(lines, line);) out << pad << "  " << line << "\n";
    }
    for (const auto& [name, child] : children_) {
      out << pad << name << ":\n";
      child->Write(out, indent + 2);
    }
  }

 private:
  struct Field {
    std::string name;
    Reader read;
    Writer write;
    bool mapping = false;
  };

  std::string Join(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  std::string KnownKeys() const {
    std::string list;
    for (const Field& field : fields_) list += (list.empty() ? "" : ", ") + field.name;
    for (const auto& [name, child] : children_) list += (list.empty() ? "" : ", ") + name;
    return list;
  }

  std::string path_;
  std::vector<Field> fields_;
  std::vector<std::pair<std::string, std::unique_ptr<Section>>> children_;
};

void Describe(VehicleLimits* l, Section* s) {
  s->Real("wheelbase_m", &l->wheelbase_m);
  s->Real("min_speed_mps", &l->min_speed_mps);
  s->Real("max_speed_mps", &l->max_speed_mps);
  s->Real("max_acceleration_mps2", &l->max_acceleration_mps2);
  s->Real("min_acceleration_mps2", &l->min_acceleration_mps2);
  s->Real("max_steering_rad", &l->max_steering_rad);
  s->Real("max_steering_rate_radps", &l->max_steering_rate_radps);
  s->Real("max_lateral_acceleration_mps2", &l->max_lateral_acceleration_mps2);
}

void Describe(SamplerOptions* o, Section* s) {
  s->Real("horizon_s", &o->horizon_s);
  s->Real("step_s", &o->step_s);
  s->Integer("min_control_steps", &o->min_control_steps);
  s->Integer("max_control_steps", &o->max_control_steps);
  s->Integer64("max_iterations", &o->max_iterations);
  s->Integer("max_solutions", &o->max_solutions);
  s->Integer("stall_solutions", &o->stall_solutions);
  s->Real("stall_improvement_m", &o->stall_improvement_m);
  s->Unsigned32("seed", &o->seed);
  s->Real("risk_weight", &o->risk_weight);
  s->Real("effort_weight", &o->effort_weight);
  s->Real("goal_progress_m", &o->goal_progress_m);
  s->Real("progress_bias", &o->progress_bias);
  s->Real("progress_noise", &o->progress_noise);
  s->Real("lateral_sample_m", &o->lateral_sample_m);
  s->Real("padding_deceleration_mps2", &o->padding_deceleration_mps2);
  s->Flag("require_stoppable", &o->require_stoppable);
  s->Flag("quiet_ompl", &o->quiet_ompl);
  // deadline_ms, reference_speed_mps, ego_length_m, ego_width_m and forbid_weight_threshold
  // are set by the cycle (PlannerOptions), not read here.
  Describe(&o->limits, &s->Child("limits"));
}

void Describe(RefinementOptions* o, Section* s) {
  s->Real("speed_weight", &o->speed_weight);
  s->Real("lateral_offset_weight", &o->lateral_offset_weight);
  s->Real("acceleration_weight", &o->acceleration_weight);
  s->Real("jerk_weight", &o->jerk_weight);
  s->Real("steering_rate_weight", &o->steering_rate_weight);
  s->Real("proximity_weight", &o->proximity_weight);
  s->Real("soft_margin_m", &o->soft_margin_m);
  s->Real("softplus_sharpness_per_m", &o->softplus_sharpness_per_m);
  s->Real("clearance_margin_m", &o->clearance_margin_m);
  s->Real("clearance_softmin_sharpness_per_m", &o->clearance_softmin_sharpness_per_m);
  s->Integer("ego_discs", &o->ego_discs);
  s->Flag("relax_clearance_to_warm_start", &o->relax_clearance_to_warm_start);
  s->Real("rollout_tolerance", &o->rollout_tolerance);
  s->Integer("max_iterations", &o->max_iterations);
  s->Integer("max_evaluations", &o->max_evaluations);
  s->Real("max_wall_time_s", &o->max_wall_time_s);
  s->Real("tolerance", &o->tolerance);
  s->Integer("print_level", &o->print_level);
  s->Flag("derivative_test", &o->derivative_test);
  auto* ipopt = &o->ipopt_options;
  s->Mapping(
      "ipopt_options",
      [ipopt](const YAML::Node& value, const std::string& where) {
        if (!value.IsMap() && !value.IsNull())
          throw std::invalid_argument(where + ": expected a mapping of Ipopt option names to values");
        ipopt->clear();
        if (value.IsNull()) return;
        for (const auto& entry : value) {
          if (!entry.first.IsScalar() || !entry.second.IsScalar())
            throw std::invalid_argument(where + ": each entry must be 'name: value'");
          ipopt->emplace_back(entry.first.Scalar(), entry.second.Scalar());
        }
      },
      [ipopt] {
        if (ipopt->empty()) return std::string("{}");
        std::string lines;
        for (const auto& [name, value] : *ipopt) lines += name + ": " + Quoted(value) + "\n";
        return lines;
      });
}

void Describe(collision::CollisionWorldOptions* o, Section* s) {
  s->Real("time_scale_m_per_s", &o->time_scale_m_per_s);
  s->Real("query_thickness_s", &o->query_thickness_s);
  s->Real("slice_duration_s", &o->slice_duration_s);
  s->Real("road_edge_thickness_m", &o->road_edge_thickness_m);
  s->Real("map_object_weight", &o->map_object_weight);
  s->Real("infinite_time_margin_s", &o->infinite_time_margin_s);
}

void Describe(PlannerOptions* o, Section* s) {
  s->Text("refiner", &o->refiner);
  s->Real("deadline_ms", &o->deadline_ms);
  s->Real("refinement_reserve_ms", &o->refinement_reserve_ms);
  s->Real("verification_reserve_ms", &o->verification_reserve_ms);
  s->Real("teardown_reserve_us_per_object", &o->teardown_reserve_us_per_object);
  s->Real("min_sampling_ms", &o->min_sampling_ms);
  s->Real("forbid_weight_threshold", &o->forbid_weight_threshold);
  s->Real("agent_cover_excess_m", &o->agent_cover_excess_m);
  s->Integer("max_agent_discs", &o->max_agent_discs);
  s->Real("max_static_obstacle_width_m", &o->max_static_obstacle_width_m);
  s->Real("static_cover_excess_m", &o->static_cover_excess_m);
  s->Integer("max_static_obstacle_discs", &o->max_static_obstacle_discs);
  s->Real("obstacle_selection_radius_m", &o->obstacle_selection_radius_m);
  s->Real("road_edge_selection_gap_m", &o->road_edge_selection_gap_m);
  s->Integer("refinement_passes", &o->refinement_passes);
  s->Real("fallback_deceleration_mps2", &o->fallback_deceleration_mps2);
  s->Real("emergency_deceleration_mps2", &o->emergency_deceleration_mps2);
  s->Flag("hold_speed_when_no_stop_is_clear", &o->hold_speed_when_no_stop_is_clear);
  s->Real("swerve_when_no_stop_is_clear_m", &o->swerve_when_no_stop_is_clear_m);
  s->Real("parking_area_speed_mps", &o->parking_area_speed_mps);
  s->Real("parking_area_radius_m", &o->parking_area_radius_m);
  Describe(&o->sampler, &s->Child("sampler"));
  Describe(&o->refinement, &s->Child("refinement"));
  Describe(&o->world, &s->Child("world"));
}

void Describe(HypothesisOptions* o, Section* s) {
  s->Real("existence_threshold", &o->existence_threshold);
  s->Real("mode_probability_floor", &o->mode_probability_floor);
  s->Real("observed_constant_velocity_probability", &o->observed_constant_velocity_probability);
  s->Real("observed_max_acceleration_mps2", &o->observed_max_acceleration_mps2);
  s->Flag("drop_hidden_inside_observed", &o->drop_hidden_inside_observed);
  s->Real("observed_vehicle_max_curvature_per_m", &o->observed_vehicle_max_curvature_per_m);
  s->Real("emergence_probability", &o->emergence_probability);
  s->Real("emergence_gate_m", &o->emergence_gate_m);
  s->Real("min_heading_displacement_m", &o->min_heading_displacement_m);
  AgentType* type = &o->class_without_class_head;
  s->Scalar(
      "class_without_class_head",
      [type](const std::string& text, const std::string& where) {
        try {
          *type = ParseAgentType(text);
        } catch (const std::invalid_argument& e) {
          throw std::invalid_argument(where + ": " + e.what());
        }
      },
      [type] { return std::string(AgentTypeName(*type)); });
  s->Real("vehicle_length_m", &o->vehicle_length_m);
  s->Real("vehicle_width_m", &o->vehicle_width_m);
  s->Real("pedestrian_length_m", &o->pedestrian_length_m);
  s->Real("pedestrian_width_m", &o->pedestrian_width_m);
  s->Real("cyclist_length_m", &o->cyclist_length_m);
  s->Real("cyclist_width_m", &o->cyclist_width_m);
  s->Real("other_length_m", &o->other_length_m);
  s->Real("other_width_m", &o->other_width_m);
}

void Describe(WorstCaseOptions* o, Section* s) {
  s->Real("route_spacing_m", &o->route_spacing_m);
  s->Real("route_horizon_m", &o->route_horizon_m);
  s->Real("lateral_range_m", &o->lateral_range_m);
  s->Real("pedestrian_speed_mps", &o->pedestrian_speed_mps);
  s->Real("cyclist_speed_mps", &o->cyclist_speed_mps);
  s->Real("vehicle_speed_mps", &o->vehicle_speed_mps);
  s->Real("vehicle_lane_distance_m", &o->vehicle_lane_distance_m);
  s->Real("min_phantom_separation_m", &o->min_phantom_separation_m);
  s->Integer("max_phantoms", &o->max_phantoms);
  s->Real("boundary_tolerance_m", &o->boundary_tolerance_m);
}

/// The whole file's table, bound to `config`.
std::unique_ptr<Section> Describe(PlannerConfig* config) {
  auto root = std::make_unique<Section>("");
  Describe(&config->hypotheses, &root->Child("hypotheses"));
  Describe(&config->worst_case, &root->Child("worst_case"));
  Describe(&config->planner, &root->Child("planner"));
  return root;
}

/// The YAML path of the struct a validation message starts with ("SamplerOptions.step_s = ...").
std::string PathOfValidationField(const std::string& message) {
  static const std::map<std::string, std::string> kSections = {
      {"HypothesisOptions", "hypotheses"},       {"WorstCaseOptions", "worst_case"},
      {"PlannerOptions", "planner"},             {"SamplerOptions", "planner.sampler"},
      {"VehicleLimits", "planner.sampler.limits"}, {"RefinementOptions", "planner.refinement"},
      {"CollisionWorldOptions", "planner.world"},
  };
  const std::size_t dot = message.find('.');
  if (dot == std::string::npos) return "";
  const auto section = kSections.find(message.substr(0, dot));
  if (section == kSections.end()) return "";
  std::size_t end = dot + 1;
  while (end < message.size() && (std::isalnum(static_cast<unsigned char>(message[end])) ||
                                  message[end] == '_' || message[end] == '.'))
    ++end;
  return section->second + "." + message.substr(dot + 1, end - dot - 1);
}

}  // namespace

PlannerConfig ParsePlannerConfigYaml(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::invalid_argument(source_name + ":" + std::to_string(e.mark.line + 1) +
                                ": malformed YAML: " + e.msg);
  }
  PlannerConfig config;
  std::map<std::string, int> lines;
  Describe(&config)->Read(root, source_name, &lines);
  // reference_speed_mps is not read: each cycle sets it to the goal's desired speed clamped to
  // the limits. Validate with the default clamped the same way, so that limits below it (a
  // max_speed_mps under 8 m/s) load; inverted limits are left for the validation to name.
  SamplerOptions& sampler = config.planner.sampler;
  if (sampler.limits.min_speed_mps <= sampler.limits.max_speed_mps)
    sampler.reference_speed_mps = std::clamp(sampler.reference_speed_mps,
                                             sampler.limits.min_speed_mps,
                                             sampler.limits.max_speed_mps);
  try {
    ValidateHypothesisOptions(config.hypotheses);
    ValidateWorstCaseOptions(config.worst_case);
    ValidatePlannerOptions(config.planner);
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    const auto line = lines.find(PathOfValidationField(message));
    throw std::invalid_argument(source_name +
                                (line == lines.end() ? "" : ":" + std::to_string(line->second)) +
                                ": " + message);
  }
  return config;
}

PlannerConfig LoadPlannerConfig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(path + ": cannot read the planner configuration");
  std::ostringstream text;
  text << in.rdbuf();
  return ParsePlannerConfigYaml(text.str(), path);
}

std::string PlannerConfigToYaml(const PlannerConfig& config) {
  PlannerConfig copy = config;  // The table binds mutable pointers; writing reads only.
  std::ostringstream out;
  Describe(&copy)->Write(out, 0);
  return out.str();
}

}  // namespace occplan::planners
