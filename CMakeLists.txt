cmake_minimum_required(VERSION 3.16)
project(camo VERSION 0.1.0 LANGUAGES CXX DESCRIPTION "Camouflage images, header-only C++17")

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(CAMO_TOP_LEVEL ON)
else()
  set(CAMO_TOP_LEVEL OFF)
endif()
option(CAMO_BUILD_TESTS "Build camo's tests" ${CAMO_TOP_LEVEL})
option(CAMO_BUILD_EXAMPLES "Build camo's examples (CLI, benchmark)" ${CAMO_TOP_LEVEL})
option(CAMO_SINGLE_HEADER "Tests use single_include/ instead of include/" OFF)
option(CAMO_TEST_NOEXCEPTIONS "Build the tests with -fno-exceptions -fno-rtti" OFF)

add_library(camo INTERFACE)
add_library(camo::camo ALIAS camo)
target_compile_features(camo INTERFACE cxx_std_17)
target_include_directories(camo INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

if(CAMO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAMO_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()
