# A tiny downstream project: proves that an installed occplan is usable with find_package.
cmake_minimum_required(VERSION 3.20)
project(occplan_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(occplan REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE occplan::occplan)
