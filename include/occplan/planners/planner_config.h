// The tunable parts of a planning cycle as a YAML file (docs/planner.md, "Configuration").
//
//   hypotheses: {HypothesisOptions fields}
//   worst_case: {WorstCaseOptions fields}
//   planner:    {PlannerOptions fields,
//                sampler: {SamplerOptions fields, limits: {VehicleLimits fields}},
//                refinement: {RefinementOptions fields, ipopt_options: {name: value, ...}},
//                world: {CollisionWorldOptions fields}}
//
// Every section and key is optional: what is absent keeps its default. Keys are the fields'
// names. The observation, occlusion level, seed, predictor and checkpoint are the commands'
// flags, not part of this file.
#pragma once

#include <string>

#include "occplan/planners/planner.h"
#include "occplan/predict/hypothesis_predictor.h"

namespace occplan::planners {

/// What a planner configuration file holds.
struct PlannerConfig {
  /// How predictions become hypotheses (every predictor).
  HypothesisOptions hypotheses;
  /// The worst-case predictor's phantoms.
  WorstCaseOptions worst_case;
  /// The planning cycle.
  PlannerOptions planner;
};

/// Reads a configuration. Throws std::invalid_argument with a one-line message naming
/// `source_name`, the line and the key ("planner.yaml:7: planner.sampler: unknown key
/// 'horizon'", "planner.yaml:3: planner.deadline_ms: expected a number, got 'fast'",
/// "planner.yaml:3: PlannerOptions.deadline_ms = -5: must be > 0") for malformed YAML, an
/// unknown or repeated key, a value of the wrong type, or a value out of range (the options'
/// own Validate* rules).
PlannerConfig ParsePlannerConfigYaml(const std::string& yaml_text, const std::string& source_name);

/// ParsePlannerConfigYaml of a file; throws std::invalid_argument naming the path when it cannot
/// be read.
PlannerConfig LoadPlannerConfig(const std::string& path);

/// Every field as YAML that ParsePlannerConfigYaml reads back to exactly the same values.
std::string PlannerConfigToYaml(const PlannerConfig& config);

}  // namespace occplan::planners
