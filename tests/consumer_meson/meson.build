# A Meson consumer of camo (tools/test.sh, consumers step): `dependency('camo')` from pkg-config
# (an installed camo) or, with --wrap-mode=forcefallback, from the wrap subproject (the source
# archive with tools/meson/meson.build as its overlay). The step writes subprojects/ beside a copy.
project('camo_consumer', 'cpp', default_options: ['cpp_std=c++17', 'warning_level=3', 'werror=true'])
camo_dep = dependency('camo', version: '>=0.1.0')
executable('consumer', 'main.cpp', dependencies: camo_dep)
