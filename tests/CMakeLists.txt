find_package(doctest REQUIRED)
include(doctest)

# Flags shared by every target in this directory (warnings come from camo_enable_warnings()).
set(CAMO_TEST_EXTRA_OPTIONS)
set(CAMO_TEST_EXTRA_DEFINITIONS)
if(CAMO_TEST_NOEXCEPTIONS)
  if(MSVC)
    list(APPEND CAMO_TEST_EXTRA_OPTIONS /EHs-c- /GR-)
    list(APPEND CAMO_TEST_EXTRA_DEFINITIONS _HAS_EXCEPTIONS=0)
  else()
    list(APPEND CAMO_TEST_EXTRA_OPTIONS -fno-exceptions -fno-rtti)
  endif()
endif()

# ---------------------------------------------------------------------------------------------
# camo_tests: every tests/test_*.cpp in one executable; doctest's main is in main.cpp.
# camo_limits_tests: tests/limits/test_*.cpp, files that define their own config macros (a small
# CAMO_DEFAULT_MAX_PIXELS, to run the pipeline above the default pixel limit): their own
# executable, since one file of camo_tests with another default would break the one-definition
# rule (never in a unity source with the others either).
file(GLOB CAMO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
file(GLOB CAMO_LIMITS_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/limits/test_*.cpp)
add_executable(camo_tests main.cpp ${CAMO_TEST_SOURCES})
add_executable(camo_limits_tests main.cpp ${CAMO_LIMITS_TEST_SOURCES})
# camo_limits_tests also runs the Poisson lanes on their portable pair, what compilers without
# GCC's vector extension get (limits/test_portable_lanes.cpp checks its bits): in the whole
# executable, for the one-definition rule.
target_compile_definitions(camo_limits_tests PRIVATE CAMO_DETAIL_POISSON_PAIR=1)
# CAMO_TEST_UNITY (tools/test.sh quick): the test files compiled as two unity sources, one per
# core, so the headers' templates are compiled once per group instead of once per file: the
# files that run the whole pipeline in one, the stage tests in the other. Every test file keeps
# its helpers in a namespace of its own, so they compile side by side.
option(CAMO_TEST_UNITY "Compile camo_tests as two unity sources (faster from scratch)" OFF)
if(CAMO_TEST_UNITY)
  set(CAMO_TEST_PIPELINE_FILES test_findability test_golden test_parallel test_pipeline test_search test_validation)
  set_target_properties(camo_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
  foreach(src IN LISTS CAMO_TEST_SOURCES)
    get_filename_component(stem ${src} NAME_WE)
    if(stem IN_LIST CAMO_TEST_PIPELINE_FILES)
      set_source_files_properties(${src} PROPERTIES UNITY_GROUP pipeline)
    else()
      set_source_files_properties(${src} PROPERTIES UNITY_GROUP stages)
    endif()
  endforeach()
endif()
foreach(target camo_tests camo_limits_tests)
  target_link_libraries(${target} PRIVATE doctest::doctest)
  if(NOT EMSCRIPTEN)  # test_parallel.cpp's std::thread hooks (Emscripten without -pthread: none)
    find_package(Threads REQUIRED)
    target_link_libraries(${target} PRIVATE Threads::Threads)
  endif()
  if(CAMO_SINGLE_HEADER)
    if(NOT EXISTS ${PROJECT_SOURCE_DIR}/single_include/camo/camo.hpp)
      message(FATAL_ERROR "CAMO_SINGLE_HEADER=ON but single_include/camo/camo.hpp does not exist: "
                          "run `python3 tools/amalgamate.py` first")
    endif()
    target_compile_features(${target} PRIVATE cxx_std_17)
    target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR}/single_include)
    target_compile_definitions(${target} PRIVATE CAMO_TEST_SINGLE_HEADER=1)
  else()
    target_link_libraries(${target} PRIVATE camo::camo)
  endif()
  camo_enable_warnings(${target})
  target_compile_options(${target} PRIVATE ${CAMO_TEST_EXTRA_OPTIONS})
  target_compile_definitions(${target} PRIVATE ${CAMO_TEST_EXTRA_DEFINITIONS})
  if(CAMO_TEST_NOEXCEPTIONS)
    target_compile_definitions(${target} PRIVATE DOCTEST_CONFIG_NO_EXCEPTIONS_BUT_WITH_ALL_ASSERTS)
  endif()
  target_compile_definitions(${target} PRIVATE CAMO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  doctest_discover_tests(${target})
endforeach()

# ---------------------------------------------------------------------------------------------
# camo_header_check: every public header include/camo/*.hpp compiles on its own. One generated
# one-line translation unit per header (globbed at configure time), compiled into an object
# library with the test warning flags. Always checks include/ (also in single-header mode).
set(CAMO_PUBLIC_HEADERS)
if(CAMO_HEADER_CHECK)
  file(GLOB CAMO_PUBLIC_HEADERS CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/include/camo/*.hpp)
endif()
set(CAMO_HEADER_CHECK_SOURCES)
foreach(header IN LISTS CAMO_PUBLIC_HEADERS)
  get_filename_component(name ${header} NAME_WE)
  set(tu ${CMAKE_CURRENT_BINARY_DIR}/header_check/${name}.cpp)
  set(content "#include <camo/${name}.hpp>\n")
  set(old "")
  if(EXISTS ${tu})
    file(READ ${tu} old)
  endif()
  if(NOT old STREQUAL content)  # rewrite only on change, so reconfiguring rebuilds nothing
    file(WRITE ${tu} "${content}")
  endif()
  list(APPEND CAMO_HEADER_CHECK_SOURCES ${tu})
endforeach()
if(CAMO_HEADER_CHECK_SOURCES)
  add_library(camo_header_check OBJECT ${CAMO_HEADER_CHECK_SOURCES})
  target_link_libraries(camo_header_check PRIVATE camo::camo)
  camo_enable_warnings(camo_header_check)
  target_compile_options(camo_header_check PRIVATE ${CAMO_TEST_EXTRA_OPTIONS})
  target_compile_definitions(camo_header_check PRIVATE ${CAMO_TEST_EXTRA_DEFINITIONS})
endif()
