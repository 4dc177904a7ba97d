# camo for Meson: the overlay a consumer's wrap applies to the source archive (patch_directory),
# since the repository keeps its top level to CMake. It declares camo_dep (the headers: the
# library is header-only and needs nothing else) and provides it as the dependency 'camo'.
# Use it from a consumer project:
#
#   subprojects/camo.wrap:
#     [wrap-file]
#     directory = camo-0.1.0
#     source_url = https://.../camo-0.1.0.tar.gz
#     source_filename = camo-0.1.0.tar.gz
#     source_hash = <sha256 of the archive>
#     patch_directory = camo
#     [provide]
#     camo = camo_dep
#   subprojects/packagefiles/camo/meson.build: this file
#
# and `camo_dep = dependency('camo')` in its meson.build (pkg-config finds an installed camo
# first; the wrap is the fallback). tools/test.sh's consumers step tests both ways.
# SPDX-License-Identifier: MIT
project('camo', 'cpp', version: '0.1.0', license: 'MIT', meson_version: '>=0.56.0',
        default_options: ['cpp_std=c++17'])

camo_dep = declare_dependency(include_directories: include_directories('include'))
meson.override_dependency('camo', camo_dep)
