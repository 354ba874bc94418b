# Runs one libFuzzer binary for a bounded number of inputs. New inputs go to a scratch corpus
# (WORK_DIR) so the checked-in seed corpus (CORPUS) is never modified.
# Arguments: FUZZER, CORPUS, WORK_DIR, RUNS, SECONDS, INPUT_TIMEOUT (libFuzzer -timeout, s).
file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}/corpus" "${WORK_DIR}/artifacts")
set(ENV{ASAN_OPTIONS} "detect_leaks=1:abort_on_error=0")
set(ENV{UBSAN_OPTIONS} "print_stacktrace=1:halt_on_error=1")
execute_process(
  COMMAND "${FUZZER}" -runs=${RUNS} -max_total_time=${SECONDS} -timeout=${INPUT_TIMEOUT} -rss_limit_mb=2048
          -max_len=262144 -print_final_stats=1 -artifact_prefix=${WORK_DIR}/artifacts/
          "${WORK_DIR}/corpus" "${CORPUS}"
  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(REGEX MATCH "stat::number_of_executed_units: *[0-9]+" executed "${err}")
message(STATUS "${FUZZER}: ${executed}")
if(NOT rc EQUAL 0)
  file(GLOB artifacts "${WORK_DIR}/artifacts/*")
  message(FATAL_ERROR "fuzzer failed (exit ${rc}); reproducer(s): ${artifacts}\n${err}")
endif()
