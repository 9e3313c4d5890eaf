find_package(GTest REQUIRED)
include(GoogleTest)
# One test binary per test file: tests/unit/foo_test.cpp -> foo_test.
file(GLOB test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/scenario/*_test.cpp)
foreach(src ${test_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  # The file name's prefix picks the lowest library the test needs, so a
  # module's tests build without the modules above it.
  if(name MATCHES "^tracks_")
    set(lib shark::tracks)
  elseif(name MATCHES "^sim_")
    set(lib shark::sim)
  elseif(name MATCHES "^render_")
    set(lib shark::render)
  elseif(name MATCHES "^autonomy_")
    set(lib shark::autonomy)
  else()
    set(lib shark::scenarios)
  endif()
  target_link_libraries(${name} PRIVATE ${lib} GTest::gtest_main GTest::gmock)
  # Tests that compare a module with PCL itself.
  if(name MATCHES "^autonomy_point_search")
    target_link_libraries(${name} PRIVATE pcl_deps)
  endif()
  target_compile_definitions(${name} PRIVATE
    SHARK_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared"
    SHARK_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  # Tests of batch runs start the shark binary as their worker process.
  if(name MATCHES "^batch_")
    target_compile_definitions(${name} PRIVATE SHARK_CLI="$<TARGET_FILE:shark>")
    add_dependencies(${name} shark)
  endif()
  # Every process that links the stack loads libtorch, whose start-up (its
  # operator registry, ~290 shared objects) takes ~0.7 s here before main():
  # one ctest entry per test case paid it ~380 times, ~250 of the suite's
  # ~550 CPU seconds. The binaries of quick unit tests therefore run whole
  # (one process, every case, gtest's own per-case output on failure); the
  # closed-loop and batch binaries, whose cases take seconds to minutes, keep
  # one entry per case so that ctest -j spreads them over the cores.
  if(name MATCHES "^(scenario_|batch_)")
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  else()
    add_test(NAME ${name} COMMAND ${name})
    set_tests_properties(${name} PROPERTIES TIMEOUT 600)
  endif()
endforeach()

# The CLI's exit codes and files, through the binary itself.
add_test(NAME cli_exit_codes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/exit_codes.sh $<TARGET_FILE:shark>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(cli_exit_codes PROPERTIES TIMEOUT 300)

# Batch shards through GNU Parallel (localhost) and the Slurm array script.
add_test(NAME cli_cluster_recipes
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/cluster_recipes.sh $<TARGET_FILE:shark>
                 ${CMAKE_SOURCE_DIR})
set_tests_properties(cli_cluster_recipes PROPERTIES TIMEOUT 600)
