# One helper per kind of target, so that adding a file is all it takes to add a tool or a test.

# hfc_add_tool(NAME SRC...): an executable that uses only libcommon's public headers.
function(hfc_add_tool name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE hfc_common)
  target_compile_options(${name} PRIVATE ${HFC_WARN_FLAGS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
endfunction()

# hfc_add_unit_test(NAME SRC...): a cmocka test, labelled "unit" (the sanitizer build runs these).
function(hfc_add_unit_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE hfc_common hfc_testlib)
  target_compile_options(${name} PRIVATE ${HFC_WARN_FLAGS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/tests")
  add_test(NAME unit.${name} COMMAND ${name})
  set_tests_properties(unit.${name} PROPERTIES LABELS "unit"
    ENVIRONMENT "HFC_DATA_DIR=${HFC_DATA_DIR};HFC_TEST_TMP=${CMAKE_BINARY_DIR}/tests/tmp;HFC_BIN=${CMAKE_BINARY_DIR}/bin")
endfunction()

# hfc_add_cli_test(NAME SCRIPT): a bash script driving the tools, labelled "cli".
function(hfc_add_cli_test name script)
  add_test(NAME cli.${name} COMMAND bash ${script})
  set_tests_properties(cli.${name} PROPERTIES LABELS "cli" SKIP_RETURN_CODE 77
    ENVIRONMENT "HFC_BIN=${CMAKE_BINARY_DIR}/bin;HFC_DATA_DIR=${HFC_DATA_DIR};HFC_SOURCE_DIR=${CMAKE_SOURCE_DIR};HFC_TEST_TMP=${CMAKE_BINARY_DIR}/tests/tmp")
endfunction()
