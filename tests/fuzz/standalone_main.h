// A main() that replays files through LLVMFuzzerTestOneInput without libFuzzer, for reproducing
// a crash under gdb or valgrind: compile a fuzz target with -DOCCPLAN_FUZZ_STANDALONE_MAIN and
// pass the input files as arguments. Included once, at the end of a *_fuzz.cc file.
#pragma once

#ifdef OCCPLAN_FUZZ_STANDALONE_MAIN
#include <cstdint>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    std::ifstream file(argv[i], std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(file)),
                            std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
    std::cout << argv[i] << ": ok (" << bytes.size() << " bytes)\n";
  }
  return 0;
}
#endif
