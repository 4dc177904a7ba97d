# A consumer that vendors camo with add_subdirectory (as a game engine would).
# CAMO_ROOT defaults to this repository (two levels up); pass -DCAMO_ROOT=... to override.
cmake_minimum_required(VERSION 3.16)
project(camo_consumer_add_subdirectory LANGUAGES CXX)

set(CAMO_ROOT "${CMAKE_CURRENT_SOURCE_DIR}/../.." CACHE PATH "camo source tree")
add_subdirectory(${CAMO_ROOT} camo)

if(NOT TARGET camo::camo)
  message(FATAL_ERROR "add_subdirectory(camo) did not define camo::camo")
endif()
# As a subproject camo must build nothing but its INTERFACE target.
foreach(t camo_tests camo_header_check)
  if(TARGET ${t})
    message(FATAL_ERROR "add_subdirectory(camo) created the test target ${t}")
  endif()
endforeach()
if(CAMO_BUILD_TESTS OR CAMO_BUILD_EXAMPLES OR CAMO_INSTALL)
  message(FATAL_ERROR "camo's CAMO_BUILD_TESTS/CAMO_BUILD_EXAMPLES/CAMO_INSTALL must default to "
                      "OFF in a subproject")
endif()
if(NOT CMAKE_VERSION VERSION_LESS 3.17)
  # Every target defined anywhere under camo's directory: only `camo` is allowed.
  set(dirs "${CAMO_ROOT}")
  set(targets "")
  while(dirs)
    list(POP_FRONT dirs dir)
    get_property(here DIRECTORY "${dir}" PROPERTY BUILDSYSTEM_TARGETS)
    get_property(subdirs DIRECTORY "${dir}" PROPERTY SUBDIRECTORIES)
    list(APPEND targets ${here})
    list(APPEND dirs ${subdirs})
  endwhile()
  if(NOT targets STREQUAL "camo")
    message(FATAL_ERROR "add_subdirectory(camo) created targets other than camo: ${targets}")
  endif()
endif()

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE camo::camo)

enable_testing()
add_test(NAME consumer COMMAND consumer)
