cmake_minimum_required(VERSION 3.16)

# The version has one source of truth: the CAMO_VERSION_* macros in include/camo/config.hpp.
file(STRINGS "${CMAKE_CURRENT_LIST_DIR}/include/camo/config.hpp" camo_version_lines
     REGEX "^#define CAMO_VERSION_(MAJOR|MINOR|PATCH) +[0-9]+")
foreach(camo_part MAJOR MINOR PATCH)
  set(CMAKE_MATCH_1 "")
  string(REGEX MATCH "CAMO_VERSION_${camo_part} +([0-9]+)" _ "${camo_version_lines}")
  set(camo_version_${camo_part} "${CMAKE_MATCH_1}")
  if(camo_version_${camo_part} STREQUAL "")
    message(FATAL_ERROR "camo: cannot read CAMO_VERSION_${camo_part} from include/camo/config.hpp")
  endif()
endforeach()

project(camo
  VERSION ${camo_version_MAJOR}.${camo_version_MINOR}.${camo_version_PATCH}
  DESCRIPTION "Camouflage images (Chu et al., SIGGRAPH 2010), header-only C++17"
  LANGUAGES CXX)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(CAMO_TOP_LEVEL ON)
else()
  set(CAMO_TOP_LEVEL OFF)
endif()
option(CAMO_BUILD_TESTS "Build camo's tests" ${CAMO_TOP_LEVEL})
option(CAMO_BUILD_EXAMPLES "Build camo's examples (CLI, benchmark)" ${CAMO_TOP_LEVEL})
option(CAMO_INSTALL "Generate camo's install rules (headers, CMake package, pkg-config file)" ${CAMO_TOP_LEVEL})
option(CAMO_SINGLE_HEADER "Tests use single_include/ instead of include/" OFF)
option(CAMO_TEST_NOEXCEPTIONS "Build the tests with -fno-exceptions -fno-rtti" OFF)
option(CAMO_HEADER_CHECK "With the tests, compile every public header on its own (camo_header_check)" ON)
option(CAMO_WARNINGS_AS_ERRORS "Add -Werror (/WX) to camo's own test and example targets" ON)

# Must come before any CMAKE_INSTALL_* variable is used.
include(GNUInstallDirs)

# ---------------------------------------------------------------------------------------------
# The library: header-only, so an INTERFACE target. It carries no warning flags (those are the
# user's business); camo's own targets get them through camo_enable_warnings() below.
add_library(camo INTERFACE)
add_library(camo::camo ALIAS camo)
target_compile_features(camo INTERFACE cxx_std_17)
target_include_directories(camo INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)

# Warning flags for camo's own tests, examples and header checks (never for the camo target).
if(MSVC)
  set(CAMO_WARNING_FLAGS /W4 /permissive-)
  set(CAMO_WERROR_FLAG /WX)
else()
  set(CAMO_WARNING_FLAGS -Wall -Wextra -Wshadow -Wconversion -pedantic)
  set(CAMO_WERROR_FLAG -Werror)
endif()
if(CAMO_WARNINGS_AS_ERRORS)
  list(APPEND CAMO_WARNING_FLAGS ${CAMO_WERROR_FLAG})
endif()
# camo_enable_warnings(<target>...): the project's warning set on camo's own targets.
function(camo_enable_warnings)
  foreach(t IN LISTS ARGN)
    target_compile_options(${t} PRIVATE ${CAMO_WARNING_FLAGS})
  endforeach()
endfunction()

if(CAMO_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAMO_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# ---------------------------------------------------------------------------------------------
# Install: headers, an exported target camo::camo, a CMake package (camoConfig.cmake and a
# version file) and camo.pc. camo is architecture independent, so the package files go under
# share/ (both find_package and pkg-config search there).
if(CAMO_INSTALL)
  include(CMakePackageConfigHelpers)
  set(CAMO_INSTALL_CMAKEDIR "${CMAKE_INSTALL_DATADIR}/cmake/camo"
      CACHE STRING "Where camoConfig.cmake is installed (relative to the prefix)")
  set(CAMO_INSTALL_PKGCONFIGDIR "${CMAKE_INSTALL_DATADIR}/pkgconfig"
      CACHE STRING "Where camo.pc is installed (relative to the prefix)")

  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
          FILES_MATCHING PATTERN "*.hpp")
  install(TARGETS camo EXPORT camoTargets)
  install(EXPORT camoTargets
          NAMESPACE camo::
          FILE camoTargets.cmake
          DESTINATION ${CAMO_INSTALL_CMAKEDIR})

  configure_package_config_file(
    ${CMAKE_CURRENT_SOURCE_DIR}/cmake/camoConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/camoConfig.cmake
    INSTALL_DESTINATION ${CAMO_INSTALL_CMAKEDIR})
  write_basic_package_version_file(
    ${CMAKE_CURRENT_BINARY_DIR}/camoConfigVersion.cmake
    VERSION ${PROJECT_VERSION}
    COMPATIBILITY SameMajorVersion
    ARCH_INDEPENDENT)
  install(FILES
            ${CMAKE_CURRENT_BINARY_DIR}/camoConfig.cmake
            ${CMAKE_CURRENT_BINARY_DIR}/camoConfigVersion.cmake
          DESTINATION ${CAMO_INSTALL_CMAKEDIR})

  # camo.pc is relocatable: its prefix is derived from its own location (${pcfiledir}), so
  # `cmake --install --prefix DIR` and moved trees work.
  set(camo_pc_dir "${CAMO_INSTALL_PKGCONFIGDIR}")
  if(NOT IS_ABSOLUTE "${camo_pc_dir}")
    set(camo_pc_dir "${CMAKE_INSTALL_PREFIX}/${camo_pc_dir}")
  endif()
  file(RELATIVE_PATH camo_pc_up "${camo_pc_dir}" "${CMAKE_INSTALL_PREFIX}")
  string(REGEX REPLACE "/$" "" camo_pc_up "${camo_pc_up}")
  if(camo_pc_up STREQUAL "")
    set(CAMO_PC_PREFIX "\${pcfiledir}")
  else()
    set(CAMO_PC_PREFIX "\${pcfiledir}/${camo_pc_up}")
  endif()
  if(IS_ABSOLUTE "${CMAKE_INSTALL_INCLUDEDIR}")
    set(CAMO_PC_INCLUDEDIR "${CMAKE_INSTALL_INCLUDEDIR}")
  else()
    set(CAMO_PC_INCLUDEDIR "\${prefix}/${CMAKE_INSTALL_INCLUDEDIR}")
  endif()
  configure_file(${CMAKE_CURRENT_SOURCE_DIR}/cmake/camo.pc.in
                 ${CMAKE_CURRENT_BINARY_DIR}/camo.pc @ONLY)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/camo.pc DESTINATION ${CAMO_INSTALL_PKGCONFIGDIR})
endif()
