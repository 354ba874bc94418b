# occplan planner configuration: every key with its default (occplan plan --print-config).
# Use with --config FILE; keys left out keep their defaults. What each key means: the
# doc comments of the options structs (include/occplan/planners/planner.h, sampler.h,
# refinement.h, trajectory.h, collision/world.h, predict/hypotheses.h,
# predict/hypothesis_predictor.h) and docs/planner.md.
hypotheses:
  existence_threshold: 0.5
  mode_probability_floor: 0.05
  observed_constant_velocity_probability: 0.5
  observed_max_acceleration_mps2: 8
  drop_hidden_inside_observed: true
  observed_vehicle_max_curvature_per_m: 0.25
  emergence_probability: 0
  emergence_gate_m: 0
  min_heading_displacement_m: 0.5
  class_without_class_head: vehicle
  vehicle_length_m: 4.5
  vehicle_width_m: 1.9
  pedestrian_length_m: 0.6
  pedestrian_width_m: 0.6
  cyclist_length_m: 1.8
  cyclist_width_m: 0.6
  other_length_m: 1
  other_width_m: 1
worst_case:
  route_spacing_m: 5
  route_horizon_m: 50
  lateral_range_m: 20
  pedestrian_speed_mps: 2.5
  cyclist_speed_mps: 8
  vehicle_speed_mps: 15
  vehicle_lane_distance_m: 2
  min_phantom_separation_m: 1.5
  max_phantoms: 40
  boundary_tolerance_m: 0.02
planner:
  refiner: "ipopt"
  deadline_ms: 50
  refinement_reserve_ms: 20
  verification_reserve_ms: 2
  teardown_reserve_us_per_object: 0.3
  min_sampling_ms: 1
  forbid_weight_threshold: 0.3
  agent_cover_excess_m: 0.15
  max_agent_discs: 8
  max_static_obstacle_width_m: 3
  static_cover_excess_m: 0.25
  max_static_obstacle_discs: 8
  obstacle_selection_radius_m: 5
  road_edge_selection_gap_m: 1
  refinement_passes: 2
  fallback_deceleration_mps2: 4
  emergency_deceleration_mps2: 6
  hold_speed_when_no_stop_is_clear: true
  swerve_when_no_stop_is_clear_m: 1.5
  parking_area_speed_mps: 4.17
  parking_area_radius_m: 15
  sampler:
    horizon_s: 4
    step_s: 0.1
    min_control_steps: 1
    max_control_steps: 5
    max_iterations: 20000
    max_solutions: 0
    stall_solutions: 8
    stall_improvement_m: 0.5
    seed: 1
    risk_weight: 20
    effort_weight: 0.2
    goal_progress_m: 0
    progress_bias: 0.5
    progress_noise: 0.15
    lateral_sample_m: 3.5
    padding_deceleration_mps2: 4
    require_stoppable: true
    quiet_ompl: true
    limits:
      wheelbase_m: 2.8
      min_speed_mps: 0
      max_speed_mps: 15
      max_acceleration_mps2: 2.5
      min_acceleration_mps2: -6
      max_steering_rad: 0.5
      max_steering_rate_radps: 0.6
      max_lateral_acceleration_mps2: 4
  refinement:
    speed_weight: 1
    lateral_offset_weight: 0.5
    acceleration_weight: 0.2
    jerk_weight: 0.05
    steering_rate_weight: 1
    proximity_weight: 10
    soft_margin_m: 1
    softplus_sharpness_per_m: 4
    clearance_margin_m: 0.2
    clearance_softmin_sharpness_per_m: 10
    ego_discs: 3
    relax_clearance_to_warm_start: true
    rollout_tolerance: 0.05
    max_iterations: 50
    max_evaluations: 400
    max_wall_time_s: 0.1
    tolerance: 1e-06
    print_level: 0
    derivative_test: false
    ipopt_options: {}
  world:
    time_scale_m_per_s: 10
    query_thickness_s: 0.001
    slice_duration_s: 0.1
    road_edge_thickness_m: 0.2
    map_object_weight: 1
    infinite_time_margin_s: 1
