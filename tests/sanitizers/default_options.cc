// The sanitizer runtime options of the asan preset (CMakePresets.json), compiled into the
// sanitized unit tests of tests/sanitizers/ so that they hold however the tests are started
// (ctest, by hand). ASAN_OPTIONS, LSAN_OPTIONS and UBSAN_OPTIONS in the environment still win.
// The runtimes call these functions before main; they are part of the sanitizers' public
// interface (sanitizer/common_interface_defs.h).

extern "C" {

const char* __asan_default_options() {
  return "detect_leaks=1:halt_on_error=1:strict_string_checks=1";
}

const char* __lsan_default_options() {
  return "suppressions=" OCCPLAN_LSAN_SUPPRESSIONS ":print_suppressions=0";
}

const char* __ubsan_default_options() {
  return "print_stacktrace=1:halt_on_error=1:suppressions=" OCCPLAN_UBSAN_SUPPRESSIONS;
}

}  // extern "C"
