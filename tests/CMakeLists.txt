# Unit tests: tests/unit/test_<module>.c, each a cmocka program.
# CLI tests: tests/cli/test_<tool>.sh, bash scripts using tests/cli/lib.sh.
# Fuzz targets: tests/fuzz/fuzz_<parser>.c, built with HFC_ENABLE_FUZZ (clang).
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/tests/tmp)
add_library(hfc_testlib STATIC unit/hfc_test.c)
target_link_libraries(hfc_testlib PUBLIC hfc_common cmocka)
target_include_directories(hfc_testlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/unit)
target_compile_options(hfc_testlib PRIVATE ${HFC_WARN_FLAGS})

file(GLOB _unit CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.c")
foreach(src ${_unit})
  get_filename_component(name ${src} NAME_WE)
  hfc_add_unit_test(${name} ${src})
endforeach()

# One shared 8-camera 512x512 synthetic studio (the full preset's cameras; 2 performance frames,
# 3 scan frames, 16 frames per board sequence; about 30 s), rendered once per test run for the
# calibration, reconstruction and rigging tests: a CLI test named test_*_studio8.sh requires it
# and finds it in $HFC_STUDIO8.
set(HFC_STUDIO8 "${CMAKE_BINARY_DIR}/tests/tmp/studio8")
add_test(NAME fixture.studio8
  COMMAND ${CMAKE_COMMAND} -E env HFC_DATA_DIR=${HFC_DATA_DIR}
          $<TARGET_FILE:hfc-synth> --preset full --cameras 8 --frames 2 --quiet -o ${HFC_STUDIO8})
set_tests_properties(fixture.studio8 PROPERTIES FIXTURES_SETUP studio8 LABELS "cli")

file(GLOB _cli CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cli/test_*.sh")
foreach(src ${_cli})
  get_filename_component(name ${src} NAME_WE)
  hfc_add_cli_test(${name} ${src})
  if(name MATCHES "_studio8$")
    set_tests_properties(cli.${name} PROPERTIES FIXTURES_REQUIRED studio8)
    set_property(TEST cli.${name} APPEND PROPERTY ENVIRONMENT "HFC_STUDIO8=${HFC_STUDIO8}")
  endif()
endforeach()

if(HFC_ENABLE_FUZZ)
  # `cmake --build build-fuzz --target fuzzers` builds only these (scripts/fuzz.sh runs them).
  # Each also becomes a ctest (label fuzz) that replays its seed corpus once, without mutation.
  add_custom_target(fuzzers)
  file(GLOB _fuzz CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz_*.c")
  foreach(src ${_fuzz})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer ${HFC_WARN_FLAGS})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    target_link_libraries(${name} PRIVATE hfc_common)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")
    add_dependencies(fuzzers ${name})
    string(REGEX REPLACE "^fuzz_" "" _corpus ${name})
    file(GLOB _seeds CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz/corpus/${_corpus}/*")
    if(_seeds)
      add_test(NAME fuzz.${name} COMMAND ${name} ${_seeds})
      set_tests_properties(fuzz.${name} PROPERTIES LABELS "fuzz")
    endif()
  endforeach()
endif()

# Data-parallel MPI check (label mpi): a program run by tests/mpi/run_mpi_dist.sh under mpirun
# with 1 and 2 processes. Built always; skips (77) without mpirun or without MPI in the build.
add_executable(mpi_dist_train mpi/mpi_dist_train.c)
target_link_libraries(mpi_dist_train PRIVATE hfc_common)
target_compile_options(mpi_dist_train PRIVATE ${HFC_WARN_FLAGS})
set_target_properties(mpi_dist_train PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/tests")
add_test(NAME mpi.dist_train COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/mpi/run_mpi_dist.sh
         $<TARGET_FILE:mpi_dist_train>)
set_tests_properties(mpi.dist_train PROPERTIES LABELS "mpi" SKIP_RETURN_CODE 77
  ENVIRONMENT "HFC_TEST_TMP=${CMAKE_BINARY_DIR}/tests/tmp")
