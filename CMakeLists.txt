cmake_minimum_required(VERSION 3.25)
project(shark VERSION 0.1.0 LANGUAGES C CXX)  # C: PCL's VTK dependency looks for MPI_C

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(SHARK_WERROR "Treat warnings as errors (on in CI)" OFF)
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Determinism: no fused multiply-add contraction, so results do not depend on
# what the compiler chose to fuse.
add_compile_options(-ffp-contract=off -Wall -Wextra -Wpedantic)
if(SHARK_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(box2d REQUIRED CONFIG)
find_package(yaml-cpp REQUIRED CONFIG)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED CONFIG)
# GeographicLib: Debian ships only a Find module outside CMake's path.
find_library(GEOGRAPHICLIB_LIBRARY GeographicLib REQUIRED)
find_path(GEOGRAPHICLIB_INCLUDE_DIR GeographicLib/LocalCartesian.hpp REQUIRED)
add_library(geographiclib INTERFACE)
target_link_libraries(geographiclib INTERFACE ${GEOGRAPHICLIB_LIBRARY})
target_include_directories(geographiclib SYSTEM INTERFACE ${GEOGRAPHICLIB_INCLUDE_DIR})
# PCL (LiDAR odometry now, cone detection later): only the components used.
find_package(PCL 1.13 REQUIRED COMPONENTS common filters kdtree search registration segmentation)
add_library(pcl_deps INTERFACE)
target_include_directories(pcl_deps SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_link_libraries(pcl_deps INTERFACE ${PCL_LIBRARIES})
target_compile_definitions(pcl_deps INTERFACE ${PCL_DEFINITIONS})
# libtorch (the colour CNN): CPU only; kept in few files (a torch TU takes ~18 s).
find_package(Torch REQUIRED CONFIG)
add_library(torch_deps INTERFACE)
target_include_directories(torch_deps SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
target_link_libraries(torch_deps INTERFACE ${TORCH_LIBRARIES})
# oneDNN (the library under libtorch's CPU convolutions), called directly by
# the camera detector's inference (autonomy/perception/vision/dnnl_yolo.cpp).
find_package(dnnl 2.6 REQUIRED CONFIG)
# Ipopt (the MPC) and OSMesa (the camera renderer), through pkg-config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET GLOBAL ipopt)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET GLOBAL osmesa)
# NLopt (derivative-free optimisers for `shark tune`).
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET GLOBAL nlopt)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs calib3d videoio)
find_package(PNG REQUIRED)  # render/image_io.cpp writes PNGs with libpng itself
add_library(opencv_deps INTERFACE)
target_include_directories(opencv_deps SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(opencv_deps INTERFACE ${OpenCV_LIBS})

# One library per top-level folder; sources are globbed so a new file needs no
# CMake edit.
function(shark_library name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*.cpp)
  if(NOT srcs)
    message(FATAL_ERROR "shark::${name}: no sources under ${dir}/")
  endif()
  add_library(shark_${name} STATIC ${srcs})
  add_library(shark::${name} ALIAS shark_${name})
  target_include_directories(shark_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
endfunction()

add_library(shark_common INTERFACE)
add_library(shark::common ALIAS shark_common)
target_include_directories(shark_common INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})

# autonomy is the code that would run on the car: only its own types + Eigen.
shark_library(autonomy autonomy)
target_link_libraries(shark_autonomy PUBLIC shark::common Eigen3::Eigen geographiclib PRIVATE pcl_deps
                      torch_deps DNNL::dnnl PkgConfig::IPOPT opencv_deps)

shark_library(tracks tracks)
target_link_libraries(shark_tracks PUBLIC shark::common Eigen3::Eigen yaml-cpp)

shark_library(sim sim)
# sim produces autonomy's input types (autonomy/io.h is header-only) but never
# links the stack itself.
target_link_libraries(shark_sim PUBLIC shark::common shark::tracks box2d::box2d Eigen3::Eigen geographiclib)

# render draws what the car's camera sees (OSMesa, CPU) and the ground-truth
# labels; like sim it produces autonomy's input types without linking the stack.
shark_library(render render)
target_link_libraries(shark_render PUBLIC shark::common shark::tracks Eigen3::Eigen PRIVATE
                      PkgConfig::OSMESA opencv_deps PNG::PNG)

shark_library(scenarios scenarios)
target_link_libraries(shark_scenarios PUBLIC shark::tracks shark::sim shark::render shark::autonomy yaml-cpp
                      PRIVATE nlohmann_json::nlohmann_json PkgConfig::NLOPT opencv_deps)
target_compile_definitions(shark_scenarios PUBLIC
  SHARK_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
add_executable(shark ${cli_srcs})
# gperftools' tcmalloc as the shark binary's malloc (Debian's
# libtcmalloc-minimal4, linked by its file name: the -dev package would pull
# libunwind-dev): Ipopt's vectors, PCL's clouds and the per-frame buffers
# allocate and free all the time; the default scenario ran 2-5 % faster on
# the development VM (README). Results do not depend on the allocator.
find_library(TCMALLOC_MINIMAL NAMES libtcmalloc_minimal.so.4 tcmalloc_minimal REQUIRED)
target_link_libraries(shark PRIVATE shark::scenarios ${TCMALLOC_MINIMAL})

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
option(SHARK_BENCH "Build benchmarks" ON)
if(SHARK_BENCH)
  add_subdirectory(bench)
endif()
