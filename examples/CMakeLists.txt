# Examples and tools: the camo CLI and the benchmark. They use stb_image / stb_image_write from
# Debian's libstb-dev (headers only here: the implementation is compiled in stb_impl.cpp).
find_path(CAMO_STB_INCLUDE_DIR stb_image.h PATH_SUFFIXES stb)
if(NOT CAMO_STB_INCLUDE_DIR)
  message(WARNING "stb_image.h not found (install libstb-dev): the camo CLI is not built")
  return()
endif()

add_library(camo_stb STATIC stb_impl.cpp)
target_include_directories(camo_stb SYSTEM PUBLIC ${CAMO_STB_INCLUDE_DIR})
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(camo_stb PRIVATE -w)
endif()

set(CAMO_EXAMPLE_WARNINGS -Wall -Wextra -Wshadow -Wconversion -pedantic)

add_executable(camo_cli camo_cli.cpp)
set_target_properties(camo_cli PROPERTIES OUTPUT_NAME camo)
target_link_libraries(camo_cli PRIVATE camo::camo camo_stb)
target_compile_definitions(camo_cli PRIVATE CAMO_ASSET_DIR="${CMAKE_CURRENT_SOURCE_DIR}/assets")
target_compile_options(camo_cli PRIVATE ${CAMO_EXAMPLE_WARNINGS})

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/camo_bench.cpp)
  add_executable(camo_bench camo_bench.cpp)
  set_target_properties(camo_bench PROPERTIES OUTPUT_NAME camo-bench)
  target_link_libraries(camo_bench PRIVATE camo::camo camo_stb)
  target_compile_definitions(camo_bench PRIVATE CAMO_ASSET_DIR="${CMAKE_CURRENT_SOURCE_DIR}/assets")
  target_compile_options(camo_bench PRIVATE ${CAMO_EXAMPLE_WARNINGS})
endif()
