# One Google Benchmark program per bench/*_bench.cc.
file(GLOB OCCPLAN_BENCH_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc")
foreach(source ${OCCPLAN_BENCH_SOURCES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE occplan benchmark::benchmark benchmark::benchmark_main
                        occplan_warnings)
  # Where the shipped checkpoints (models/) are, for the benchmarks that load them.
  target_compile_definitions(${name} PRIVATE OCCPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()

# planner_stress: randomised cycles against random deadlines and the planner's edge cases
# (docs/reliability.md). A command, not a Google Benchmark: it reports figures and fails on
# exceptions or trajectories that break the dynamics.
add_executable(planner_stress planner_stress.cc)
target_link_libraries(planner_stress PRIVATE occplan nlohmann_json::nlohmann_json occplan_warnings)
target_compile_definitions(planner_stress PRIVATE OCCPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
