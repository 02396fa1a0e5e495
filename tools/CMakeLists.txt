# One executable per tools/hfc-*.c: each file is a thin main over libcommon.
file(GLOB _tools CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/hfc-*.c")
foreach(src ${_tools})
  get_filename_component(name ${src} NAME_WE)
  hfc_add_tool(${name} ${src})
endforeach()

# hfc-synth finds the shared assets (MakeHuman, CMU clips) in the configured folder by default.
if(HFC_DATA_DIR)
  target_compile_definitions(hfc-synth PRIVATE HFC_DEFAULT_DATA_DIR="${HFC_DATA_DIR}")
endif()
