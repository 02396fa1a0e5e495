# libcommon: every algorithm lives here. Areas are folders; each module is hfc_<name>.{h,c}.
# Sources are globbed per area so that a new module needs no edit here; CONFIGURE_DEPENDS
# makes the build notice added files.
set(HFC_AREAS core image io geom character render nn synth calib recon rig)
set(_srcs "")
foreach(area ${HFC_AREAS})
  file(GLOB _area_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${area}/*.c")
  list(APPEND _srcs ${_area_srcs})
endforeach()
file(GLOB _shim_srcs CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/shim/*.cc")

add_library(hfc_common STATIC ${_srcs} ${_shim_srcs})
target_include_directories(hfc_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# Warnings as errors apply to our C; the shims compile large third-party headers.
set_source_files_properties(${_srcs} PROPERTIES COMPILE_OPTIONS "${HFC_WARN_FLAGS}")
set_source_files_properties(${_shim_srcs} PROPERTIES COMPILE_OPTIONS "-Wall;-Wextra;-Wno-unused-parameter")
target_link_libraries(hfc_common
  PUBLIC OpenMP::OpenMP_C m
  PRIVATE OpenMP::OpenMP_CXX OpenImageIO::OpenImageIO ${OpenCV_LIBS} cjson)
target_include_directories(hfc_common PRIVATE ${OpenCV_INCLUDE_DIRS})
# PNG is decoded with libpng directly (io/hfc_png.c): OIIO 2.4's PNG reader leaves libpng's
# default handlers in place, and they print to stderr on corrupt files.
find_package(PNG REQUIRED)
target_link_libraries(hfc_common PRIVATE PNG::PNG)
# Neural-network GEMMs (nn/): OpenBLAS's CBLAS, found through pkg-config (Debian libopenblas-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENBLAS REQUIRED IMPORTED_TARGET openblas)
target_link_libraries(hfc_common PRIVATE PkgConfig::OPENBLAS)
# oneDNN is the fast convolution path (nn/hfc_nn_conv_dnnl.c); without it the im2col + BLAS
# reference is used.
# Debian's dnnl-config.cmake demands OpenCL (its GPU runtime), so find the C library directly.
find_path(HFC_DNNL_INCLUDE_DIR dnnl.h)
find_library(HFC_DNNL_LIBRARY dnnl)
if(HFC_DNNL_INCLUDE_DIR AND HFC_DNNL_LIBRARY)
  target_include_directories(hfc_common PRIVATE ${HFC_DNNL_INCLUDE_DIR})
  target_link_libraries(hfc_common PRIVATE ${HFC_DNNL_LIBRARY})
  target_compile_definitions(hfc_common PRIVATE HFC_HAVE_DNNL)
  message(STATUS "hifecap: oneDNN found (${HFC_DNNL_LIBRARY}): fast convolution path on")
else()
  message(STATUS "hifecap: oneDNN not found: convolutions use the im2col + BLAS reference")
endif()
# MPI for nn/hfc_nn_dist.c only (data-parallel training); without it that file builds a stub.
if(MPI_C_FOUND)
  target_link_libraries(hfc_common PRIVATE MPI::MPI_C)
  set_property(SOURCE ${CMAKE_CURRENT_SOURCE_DIR}/nn/hfc_nn_dist.c APPEND PROPERTY
    COMPILE_DEFINITIONS HFC_HAVE_MPI=1)
endif()

# Calibration bundle adjustment (shim/hfc_ceres_*.cc), point-cloud filtering and Poisson surface
# reconstruction (shim/hfc_pcl_*.cc), kd-trees through FLANN's C API (recon/), and the sparse
# Cholesky of the bone-heat weights (rig/, CHOLMOD). Only the needed PCL components are asked for:
# the full set drags in VTK.
find_package(Ceres REQUIRED)
target_link_libraries(hfc_common PRIVATE Ceres::ceres)
find_package(PCL 1.10 REQUIRED COMPONENTS common kdtree search filters features surface)
target_include_directories(hfc_common PRIVATE ${PCL_INCLUDE_DIRS})
# PCL_LIBRARIES also lists VTK's and Qt's targets (for PCL's viewers); the PCL libraries bring
# their own run-time dependencies, so only they are linked.
set(HFC_PCL_LIBS ${PCL_LIBRARIES})
list(FILTER HFC_PCL_LIBS INCLUDE REGEX "^pcl_|^Boost::|^FLANN::")
target_link_libraries(hfc_common PRIVATE ${HFC_PCL_LIBS})
target_compile_definitions(hfc_common PRIVATE ${PCL_DEFINITIONS})
find_path(HFC_FLANN_INCLUDE_DIR flann/flann.h REQUIRED)
find_library(HFC_FLANN_LIBRARY flann REQUIRED)
target_include_directories(hfc_common PRIVATE ${HFC_FLANN_INCLUDE_DIR})
target_link_libraries(hfc_common PRIVATE ${HFC_FLANN_LIBRARY})
find_path(HFC_CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(HFC_CHOLMOD_LIBRARY cholmod REQUIRED)
target_include_directories(hfc_common PRIVATE ${HFC_CHOLMOD_INCLUDE_DIR})
target_link_libraries(hfc_common PRIVATE ${HFC_CHOLMOD_LIBRARY})
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
target_link_libraries(hfc_common PRIVATE Eigen3::Eigen)
