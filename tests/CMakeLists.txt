find_package(GTest REQUIRED)
include(GoogleTest)

add_library(cleftplate_testing STATIC support/shapes.cpp support/cases.cpp)
target_link_libraries(cleftplate_testing PUBLIC cleftplate_core)
target_include_directories(cleftplate_testing PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

add_executable(cleftplate_tests
  mesh/io_test.cpp
  mesh/clean_test.cpp
  mesh/topology_test.cpp
  mesh/geometry_test.cpp
  mesh/laplacian_test.cpp
  mesh/sparse_cholesky_test.cpp
  mesh/spatial_test.cpp
  mesh/intersections_test.cpp
  mesh/units_test.cpp
  app/render_test.cpp
  plate/printability_test.cpp
  anatomy/phantom_test.cpp
  anatomy/sculpted_test.cpp
  pipeline/jaw_shape_test.cpp
  anatomy/template_test.cpp
  anatomy/handedness_test.cpp
  registration/procrustes_test.cpp
  registration/arap_test.cpp
  registration/register_test.cpp
  plate/plate_test.cpp
  plate/nasal_stent_test.cpp
  plate/solidify_test.cpp
  landmarks/operators_test.cpp
  landmarks/cross_check_test.cpp
  landmarks/arch_frame_test.cpp
)
target_link_libraries(cleftplate_tests PRIVATE cleftplate_testing GTest::gtest_main)
gtest_discover_tests(cleftplate_tests DISCOVERY_TIMEOUT 60)

# The network's own tests link libtorch; kept apart so that the rest builds and links fast.
add_executable(cleftplate_network_tests landmarks/network_test.cpp landmarks/cleftmeter_test.cpp pipeline/design_test.cpp
                                        pipeline/handedness_test.cpp)
target_link_libraries(cleftplate_network_tests PRIVATE cleftplate_pipeline cleftplate_landmarks cleftplate_testing GTest::gtest_main)
gtest_discover_tests(cleftplate_network_tests DISCOVERY_TIMEOUT 60)

# The command line as a user meets it: exit codes and error lines.
add_test(NAME cli.malformed_inputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/malformed_inputs.sh $<TARGET_FILE:cleftplate>
                 ${CMAKE_CURRENT_SOURCE_DIR}/data/malformed)
add_test(NAME cli.check
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/check.sh $<TARGET_FILE:cleftplate>
                 ${CMAKE_SOURCE_DIR}/assets/demo)

add_executable(make_demo_assets support/make_demo_assets.cpp)
target_link_libraries(make_demo_assets PRIVATE cleftplate_testing)
add_test(NAME cli.phantom COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/phantom.sh $<TARGET_FILE:cleftplate>)
add_test(NAME cli.register COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/register.sh $<TARGET_FILE:cleftplate>)
add_test(NAME cli.batch COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/batch.sh $<TARGET_FILE:cleftplate>)
add_test(NAME cli.landmarks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/landmarks.sh $<TARGET_FILE:cleftplate>)
add_test(NAME cli.design COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/design.sh $<TARGET_FILE:cleftplate>)

# The web GUI's REST API against a server in the test's process.
add_executable(cleftplate_server_tests app/server_test.cpp)
target_link_libraries(cleftplate_server_tests PRIVATE cleftplate_app cleftplate_landmarks cleftplate_testing PkgConfig::HTTPLIB GTest::gtest_main)
gtest_discover_tests(cleftplate_server_tests DISCOVERY_TIMEOUT 60)

# The web GUI's server as a process, and the GUI itself in Debian's chromium.
add_test(NAME cli.serve COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/serve.sh $<TARGET_FILE:cleftplate>)
add_test(NAME web.gui COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/gui.sh $<TARGET_FILE:cleftplate>
                              ${CMAKE_BINARY_DIR}/Testing/artifacts)
