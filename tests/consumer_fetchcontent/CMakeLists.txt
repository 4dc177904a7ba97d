# A consumer that gets camo with CMake's FetchContent, as most projects do today (from a release
# archive or a git tag). Offline: tools/test.sh consumers packs this checkout into a source
# archive (CMakeLists.txt, LICENSE, README.md, cmake/, include/, single_include/) and passes
# -DCAMO_ARCHIVE=<file> -DCAMO_ARCHIVE_SHA256=<hash>.
cmake_minimum_required(VERSION 3.16)
project(camo_consumer_fetchcontent LANGUAGES CXX)

set(CAMO_ARCHIVE "" CACHE FILEPATH "a source archive of camo (.tar.gz)")
set(CAMO_ARCHIVE_SHA256 "" CACHE STRING "its SHA-256")
if(NOT EXISTS "${CAMO_ARCHIVE}" OR CAMO_ARCHIVE_SHA256 STREQUAL "")
  message(FATAL_ERROR "give -DCAMO_ARCHIVE=<camo source archive> and -DCAMO_ARCHIVE_SHA256=<its hash>")
endif()

include(FetchContent)
FetchContent_Declare(camo URL "file://${CAMO_ARCHIVE}" URL_HASH SHA256=${CAMO_ARCHIVE_SHA256})
FetchContent_MakeAvailable(camo)

if(NOT TARGET camo::camo)
  message(FATAL_ERROR "FetchContent_MakeAvailable(camo) did not define camo::camo")
endif()
foreach(t camo_tests camo_header_check camo_cli)
  if(TARGET ${t})
    message(FATAL_ERROR "FetchContent_MakeAvailable(camo) created the target ${t}")
  endif()
endforeach()
if(NOT camo_SOURCE_DIR MATCHES "_deps")
  message(FATAL_ERROR "camo was not fetched into the build tree: ${camo_SOURCE_DIR}")
endif()

add_executable(consumer ${CMAKE_CURRENT_SOURCE_DIR}/../consumer_find_package/main.cpp)
target_link_libraries(consumer PRIVATE camo::camo)
