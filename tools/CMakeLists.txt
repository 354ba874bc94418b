# fault_injection: SIGKILLs occplan train, evaluate and compare at random points and checks
# what is left and what a rerun gives (docs/reliability.md, "Faults"). A command, not a test
# program; CTest runs a bounded version of it (label faults).
add_executable(fault_injection fault_injection.cc)
target_link_libraries(fault_injection PRIVATE occplan nlohmann_json::nlohmann_json
                      occplan_warnings)
target_compile_definitions(fault_injection PRIVATE
    OCCPLAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    OCCPLAN_CLI="$<TARGET_FILE:occplan_cli>")
add_dependencies(fault_injection occplan_cli)

if(OCCPLAN_BUILD_TESTS)
  # 3 kills of a 12-step training, 2 killed evaluations (docs/reliability.md gives the full
  # run's command: 10+ kills and killed comparisons).
  add_test(NAME faults_kill_resume_train_and_evaluate
           COMMAND fault_injection --seed 1 --train-kills 3 --steps 12 --evaluate-kills 2
                   --evaluate-samples 8 --compare-kills 0
                   --work ${CMAKE_CURRENT_BINARY_DIR}/fault-injection)
  set_tests_properties(faults_kill_resume_train_and_evaluate PROPERTIES TIMEOUT 300
                       LABELS faults)
endif()

# positives_breakdown: where a model's positives lie, by hidden-agent kind and by the map
# (docs/results.md, "Where the positives lie"). A diagnostic command, not a test.
add_executable(positives_breakdown positives_breakdown.cc)
target_link_libraries(positives_breakdown PRIVATE occplan nlohmann_json::nlohmann_json
                      occplan_warnings)
if(OCCPLAN_BUILD_TESTS)
  # Two samples at two levels with the shipped checkpoints: the tool's positives must split
  # into matched + duplicates + far exactly (it aborts otherwise) and its JSON is written.
  add_test(NAME positives_breakdown_smoke
           COMMAND positives_breakdown --model ${PROJECT_SOURCE_DIR}/models/matchinformer-small.pt
                   --model ${PROJECT_SOURCE_DIR}/models/sceneinformer-small.pt --levels 0,1
                   --samples 2 --out ${CMAKE_CURRENT_BINARY_DIR}/positives_breakdown_smoke.json)
  set_tests_properties(positives_breakdown_smoke PROPERTIES TIMEOUT 120)
endif()
