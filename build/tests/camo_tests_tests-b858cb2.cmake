add_test( [==[rng: deterministic stream and unbiased bounded draws]==] /work/main/build/tests/camo_tests [==[--test-case=rng: deterministic stream and unbiased bounded draws]==])
set_tests_properties( [==[rng: deterministic stream and unbiased bounded draws]==] PROPERTIES WORKING_DIRECTORY /work/main/build/tests LABELS)
set( camo_tests_TESTS [==[rng: deterministic stream and unbiased bounded draws]==])
