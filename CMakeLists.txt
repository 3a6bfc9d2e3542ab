cmake_minimum_required(VERSION 3.25)
project(cleftplate VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(CLEFTPLATE_TESTS "Build the tests" ON)
option(CLEFTPLATE_BENCH "Build the benchmarks" ON)
option(CLEFTPLATE_FUZZ "Build the libFuzzer harnesses (needs clang)" OFF)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

if(CLEFTPLATE_FUZZ)
  # Everything instrumented, so that the fuzzer sees coverage and sanitizers see every access.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(CGAL REQUIRED)
find_package(TBB REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)

add_library(cleftplate_core STATIC
  src/mesh/mesh.cpp
  src/mesh/io.cpp
  src/mesh/clean.cpp
  src/mesh/topology.cpp
  src/mesh/geometry.cpp
  src/mesh/laplacian.cpp
  src/mesh/spatial.cpp
  src/mesh/intersections.cpp
  src/mesh/units.cpp
  src/mesh/remesh.cpp
  src/mesh/march.cpp
  src/mesh/fairing.cpp
  src/mesh/sparse_cholesky.cpp
  src/plate/printability.cpp
  src/plate/solidify.cpp
  src/plate/plate.cpp
  src/plate/nasal_stent.cpp
  src/anatomy/cleft.cpp
  src/anatomy/jaw_model.cpp
  src/anatomy/phantom.cpp
  src/anatomy/sculpted.cpp
  src/pipeline/jaw_shape.cpp
  src/anatomy/template.cpp
  src/app/render.cpp
  src/registration/procrustes.cpp
  src/registration/nicp.cpp
  src/registration/arap.cpp
  src/registration/buccal_extension.cpp
  src/registration/register.cpp
  src/landmarks/operators.cpp
  src/landmarks/landmarker.cpp
  src/landmarks/network_module.cpp
  src/landmarks/cleftmeter.cpp
  src/landmarks/arch_frame.cpp
  src/landmarks/cross_check.cpp
  src/landmarks/inference.cpp
  src/landmarks/plain_network.cpp
)
target_include_directories(cleftplate_core PUBLIC src ${NANOFLANN_INCLUDE_DIR} ${CHOLMOD_INCLUDE_DIR})
target_link_libraries(cleftplate_core PUBLIC Eigen3::Eigen CGAL::CGAL TBB::tbb nlohmann_json::nlohmann_json
                      ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})
target_compile_definitions(cleftplate_core PUBLIC CGAL_LINKED_WITH_TBB
                           CLEFTPLATE_ASSET_DIR="${CMAKE_SOURCE_DIR}/assets"
                           PRIVATE CLEFTPLATE_MODULE_DIR="${CMAKE_BINARY_DIR}")
target_compile_options(cleftplate_core PRIVATE -Wall -Wextra)

# The landmark network's libtorch side (landmarks/engine.h): the only code that sees libtorch, kept
# to few translation units because its headers compile slowly. Compiled once, into the module that
# the command line loads when it needs the network (libtorch's start-up then overlaps other work),
# and into a static library that the tests and benchmarks link directly.
find_package(Torch REQUIRED)
add_library(cleftplate_network_objects OBJECT
  src/landmarks/network.cpp
  src/landmarks/engine.cpp
  src/landmarks/training.cpp
)
set_target_properties(cleftplate_network_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(cleftplate_network_objects PUBLIC Eigen3::Eigen CGAL::CGAL TBB::tbb nlohmann_json::nlohmann_json
                      ${TORCH_LIBRARIES})
target_include_directories(cleftplate_network_objects PUBLIC src ${NANOFLANN_INCLUDE_DIR} ${CHOLMOD_INCLUDE_DIR})
target_compile_definitions(cleftplate_network_objects PUBLIC CGAL_LINKED_WITH_TBB
                           CLEFTPLATE_ASSET_DIR="${CMAKE_SOURCE_DIR}/assets")
target_compile_options(cleftplate_network_objects PRIVATE -Wall -Wextra)
target_precompile_headers(cleftplate_network_objects PRIVATE <torch/torch.h>)
# The module takes the project's own code from the executable that loads it (ENABLE_EXPORTS below).
add_library(cleftplate_network MODULE $<TARGET_OBJECTS:cleftplate_network_objects>)
target_link_libraries(cleftplate_network PRIVATE ${TORCH_LIBRARIES})
set_target_properties(cleftplate_network PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}")
add_library(cleftplate_landmarks STATIC $<TARGET_OBJECTS:cleftplate_network_objects>)
target_link_libraries(cleftplate_landmarks PUBLIC cleftplate_core ${TORCH_LIBRARIES})
# Linked in, the module's entry point must be there for the loader's weak reference to find it.
target_link_options(cleftplate_landmarks INTERFACE "LINKER:--undefined=cleftplate_network_module")

# The stages joined: one plate from one scan, for the command line, the batch mode and the server.
add_library(cleftplate_pipeline STATIC src/pipeline/design.cpp)
target_link_libraries(cleftplate_pipeline PUBLIC cleftplate_core)
target_compile_options(cleftplate_pipeline PRIVATE -Wall -Wextra)

# The commands, the report and the web GUI's server, as a library the tests link too.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
add_library(cleftplate_app STATIC
  src/app/check_command.cpp
  src/app/anatomy_commands.cpp
  src/app/register_command.cpp
  src/app/design_command.cpp
  src/app/inputs.cpp
  src/app/landmark_commands.cpp
  src/app/annotation_commands.cpp
  src/app/batch_command.cpp
  src/app/report.cpp
  src/app/case_store.cpp
  src/app/server.cpp
  src/app/serve_command.cpp
)
target_link_libraries(cleftplate_app PUBLIC cleftplate_pipeline CLI11::CLI11 PRIVATE PkgConfig::HTTPLIB PkgConfig::SQLITE3)
target_compile_definitions(cleftplate_app PUBLIC CLEFTPLATE_VERSION="${PROJECT_VERSION}"
                           CLEFTPLATE_WEB_DIR="${CMAKE_SOURCE_DIR}/web"
                           CLEFTPLATE_WEB_DIST="${CMAKE_BINARY_DIR}/web-dist")
target_compile_options(cleftplate_app PRIVATE -Wall -Wextra)

# The web GUI's front end, built by vite into the build tree, where `cleftplate serve` finds it.
# Needs web/node_modules (scripts/install-deps.sh installs them); without them the server runs
# with its API only and says so.
find_program(NPM_PROGRAM npm)
if(NPM_PROGRAM AND EXISTS "${CMAKE_SOURCE_DIR}/web/node_modules/vite")
  file(GLOB WEB_SOURCES CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/web/src/*")
  add_custom_command(
    OUTPUT "${CMAKE_BINARY_DIR}/web-dist/index.html"
    COMMAND "${NPM_PROGRAM}" run --silent build -- --outDir "${CMAKE_BINARY_DIR}/web-dist" --emptyOutDir --logLevel warn
    DEPENDS web/index.html web/vite.config.js web/package-lock.json ${WEB_SOURCES}
    WORKING_DIRECTORY "${CMAKE_SOURCE_DIR}/web"
    COMMENT "Building the web GUI (vite)")
  add_custom_target(web_gui ALL DEPENDS "${CMAKE_BINARY_DIR}/web-dist/index.html")
else()
  message(STATUS "web/node_modules missing: the web GUI's front end is not built (scripts/install-deps.sh installs it)")
endif()

add_executable(cleftplate src/app/main.cpp)
# All of the project's code, exported: the network module links against it when it is loaded.
target_link_libraries(cleftplate PRIVATE cleftplate_app)
target_link_options(cleftplate PRIVATE "LINKER:--whole-archive" "$<TARGET_FILE:cleftplate_core>" "LINKER:--no-whole-archive")
set_target_properties(cleftplate PROPERTIES ENABLE_EXPORTS ON)
add_dependencies(cleftplate cleftplate_network)
target_compile_options(cleftplate PRIVATE -Wall -Wextra)

if(CLEFTPLATE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CLEFTPLATE_BENCH)
  add_subdirectory(bench)
endif()
if(CLEFTPLATE_FUZZ)
  add_subdirectory(fuzz)
endif()
