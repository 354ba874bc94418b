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
