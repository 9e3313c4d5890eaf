find_package(GTest REQUIRED)
include(GoogleTest)
# One test binary per test file: tests/unit/foo_test.cpp -> foo_test.
file(GLOB test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*_test.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/scenario/*_test.cpp)
foreach(src ${test_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE shark::scenarios GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    SHARK_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared"
    SHARK_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()
