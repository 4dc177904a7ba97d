# A consumer of an INSTALLED camo: configure with -DCMAKE_PREFIX_PATH=<install prefix>.
cmake_minimum_required(VERSION 3.16)
project(camo_consumer_find_package LANGUAGES CXX)

find_package(camo REQUIRED)
message(STATUS "camo ${camo_VERSION} found in ${camo_DIR}")
if(NOT TARGET camo::camo)
  message(FATAL_ERROR "find_package(camo) did not define camo::camo")
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE camo::camo)

enable_testing()
add_test(NAME consumer COMMAND consumer)
